"""Probe (session 50): average the slot probabilities of several draws' cached renders (each a
`tools/refinement_sweep.py --cache` folder of the same scenes), slots matched to the first draw's on the
source views (Hungarian on summed probability products; no ground truth), and score as 'own masks'.

    python models/slotlifter-tabletop.run/session50/ensemble_probe.py CACHE_A CACHE_B [...]
"""
import sys
from pathlib import Path
import numpy as np, torch
from scipy.optimize import linear_sum_assignment
from slotlifter_node.training import metrics

caches = [Path(p) for p in sys.argv[1:]]
def truth(v): return v.target.instance.numpy().reshape(v.height, v.width)
def score(pairs):
    return [np.mean([f(t, l) for t, l in pairs]) for f in (metrics.foreground_ari, metrics.adjusted_rand_index, metrics.matched_miou)]
rows = {name: [] for name in ["member%d" % i for i in range(len(caches))] + ["ensemble"]}
for index in sorted(int(f.stem) for f in caches[0].glob("*.pt")):  # the scenes the first cache holds
    stored = [torch.load(c / f"{index:03d}.pt", weights_only=False)["rendered"] for c in caches]
    names = [(v.name, v.role) for v, _ in stored[0]]
    assert all([(v.name, v.role) for v, _ in s] == names for s in stored)
    probs = [torch.stack([p.slot_probs.float() for _, p in s]) for s in stored]  # [V, K, H, W]
    src = [i for i, (_, role) in enumerate(names) if role == "source"]
    aligned = [probs[0]]
    for p in probs[1:]:
        overlap = torch.einsum("vkhw,vjhw->kj", probs[0][src], p[src]).numpy()
        rows_, cols = linear_sum_assignment(-overlap)
        aligned.append(p[:, cols])
    mean = torch.stack(aligned).mean(0)
    views = [v for v, _ in stored[0]]
    for name, pr in [*(("member%d" % i, p) for i, p in enumerate(probs)), ("ensemble", mean)]:
        labels = pr.argmax(1).numpy()
        s = score([(truth(views[i]), labels[i]) for i in src])
        nv = score([(truth(views[i]), labels[i]) for i in range(len(views)) if i not in src])
        rows[name].append(s + nv)
print("| draw | FG-ARI | ARI | mIoU | NV-FG-ARI | NV-ARI | NV-mIoU |")
for name, r in rows.items():
    print(f"| {name} | " + " | ".join(f"{x:.3f}" for x in np.mean(r, 0)) + " |")
ens = np.array(rows["ensemble"]); m0 = np.array(rows["member0"])
d = ens - m0
print("ensemble - member0 paired:", " ".join(f"{x:+.3f}({s:.3f})" for x, s in zip(d.mean(0), d.std(0, ddof=1) / np.sqrt(len(d)))))
