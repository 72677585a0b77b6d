"""Session 42: the paired val 40-59 figures of the search variants, from the trial outputs beside this script (each
scene's all-pixel novel-view PSNR, as depth_edge_trial.py printed it). python THIS (in this folder)."""
import re
import numpy as np


def per_scene(path: str, name: str) -> dict[str, float]:
    scores = {}
    for line in open(path):
        if re.match(r"^\d{6} ", line) and (found := re.search(re.escape(name) + r":([\d.]+)", line)):
            scores[line.split()[0]] = float(found.group(1))
    return scores


shipped = per_scene("refine-edge-val40-49.txt", "as shipped") | per_scene("edge-val50-59.txt", "as shipped")
for label, files in (("finer", ("finer-val40-49.txt", "edge-val50-59.txt")), ("finest", ("finer-val40-49.txt", "finest-val50-59.txt"))):
    name = f"refine edge 0.1 {label}, rims bilinear"
    variant = {scene: score for path in files for scene, score in per_scene(path, name).items()}
    diff = np.array([variant[scene] - shipped[scene] for scene in sorted(shipped)])
    print(f"{name}: val 40-59 PSNR {np.mean(list(shipped.values())):.3f} -> {np.mean([variant[s] for s in shipped]):.3f} dB "
          f"(paired {diff.mean():+.3f}, se {diff.std(ddof=1) / np.sqrt(len(diff)):.3f}, {int((diff > 0).sum())} of {len(diff)} higher)")
