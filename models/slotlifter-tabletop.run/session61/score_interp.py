"""Session 61: scores the colour's mix with the source pixels (decoder.surface_source_mean, view weighting k) with the
source colours read bilinearly ("colours", as shipped) or bicubically ("bicubic"), from cache_bicubic.py's caches, by
region, paired against the shipped mix (bilinear, share 0.5, k 2). python THIS "read,share,k;..." CACHE.pt [CACHE.pt ...]"""
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
import psnr_ceiling as pc
from slotlifter_node.data.format import read_scene_meta, read_view, scene_dir
from slotlifter_node.training.metrics import paired_difference, psnr

SHIPPED = ("colours", 0.5, 2.0)
data = Path("data/tabletop-64")
cache = [entry for path in sys.argv[2:] for entry in torch.load(path)]
variants = {"as shipped": SHIPPED} | {v: (v.split(",")[0], *(float(x) for x in v.split(",")[1:])) for v in sys.argv[1].split(";")}


def weighted_mean(colours, seen, cosine, k):
    """colours [V, N, 3], seen, cosine [V, N] -> [N, 3] as measured_depth.mean_source_colour."""
    closeness = cosine.float().masked_fill(~seen, float("-inf"))
    weight = seen.float() * torch.exp(k * (closeness - closeness.amax(0, keepdim=True).clamp_min(-1.0))).nan_to_num(0.0)
    return (colours.float() * weight[..., None]).sum(0) / weight.sum(0).clamp_min(1e-12)[:, None]


views_of = {}
for entry in cache:
    views_of.setdefault(entry["scene"], []).append(entry)
regions_named = ("all", "object", "seen_table", "unseen_table", "backdrop")
scores = {name: {r: [] for r in regions_named} for name in variants}
for scene_id, entries in views_of.items():
    meta = read_scene_meta(scene_dir(data, scene_id))
    cams = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_dir(data, scene_id), c)) for c in meta.source_cameras]
    per = {name: {r: [] for r in regions_named} for name in variants}
    for e in entries:
        view = read_view(scene_dir(data, scene_id), cams[e["view"]])
        regions = pc.view_ceiling(sources, cams[e["view"]], view, 0.02).regions
        final = e["rgb"].reshape(-1, 3).double()
        mixed = e["found"] & e["seen"].any(0)
        shipped_mean = weighted_mean(e["colours"], e["seen"], e["cosine"], SHIPPED[2]).double()
        base = (final - SHIPPED[1] * shipped_mean) / (1 - SHIPPED[1])  # the model's own colour at the surface
        for name, (read, share, k) in variants.items():
            mean = weighted_mean(e[read], e["seen"], e["cosine"], k).double()
            rgb = torch.where(mixed[:, None], base + share * (mean - base), final).clamp(0, 1).numpy().reshape(*view.depth.shape, 3)
            per[name]["all"].append(psnr(torch.from_numpy(rgb), torch.from_numpy(view.rgb / 255.0)))
            for region, mask in regions.items():
                per[name][region].append(pc._region_psnr(rgb, view, mask))
    for name in variants:
        for region, values in per[name].items():
            scores[name][region].append(float(np.nanmean(values)))
scenes = len(views_of)
print(f"{scenes} val scenes ({next(iter(views_of))}..{list(views_of)[-1]}); variant = read,share,k; PSNR per image, then per scene")
base = dict(enumerate(scores["as shipped"]["all"]))
for name, values in scores.items():
    _, _, _, diff, error, higher = paired_difference(base, dict(enumerate(values["all"])))
    print(f"{name}: " + ", ".join(f"{r} {np.nanmean(v):.3f}" for r, v in values.items()) + f"; all {diff:+.3f} (se {error:.3f}, {higher} of {scenes} higher)")
