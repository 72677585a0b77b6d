"""Session 58: score variants of the colour's mix with the source pixels at the found surface from
cache_surface_mean.py's cache, by region (tools/psnr_ceiling.py's regions), paired against the shipped mix
(share 0.3, plain mean). python THIS CACHE.pt "k_table,share_table,k_object,share_object[,share_one_view];..."
(share_one_view: the share instead where one source view alone agrees with the found surface)"""
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
import psnr_ceiling as pc
from slotlifter_node.data.format import read_scene_meta, read_view, scene_dir
from slotlifter_node.training.metrics import paired_difference, psnr

SHIPPED_SHARE = 0.3
data = Path("data/tabletop-64")
cache = torch.load(sys.argv[1])
variants = {"as shipped": (0.0, 0.3, 0.0, 0.3, None)} | {v: (*(float(x) for x in v.split(",")), None)[:5] for v in sys.argv[2].split(";")}


def weighted_mean(colours, seen, cosine, k):
    """colours [V, N, 3], seen, cosine [V, N] -> [N, 3] as measured_depth.mean_source_colour."""
    weight = seen.float()
    if k > 0:
        closeness = cosine.float().masked_fill(~seen, float("-inf"))
        weight = weight * torch.exp(k * (closeness - closeness.amax(0, keepdim=True).clamp_min(-1.0))).nan_to_num(0.0)
    return (colours.float() * weight[..., None]).sum(0) / weight.sum(0).clamp_min(1e-12)[:, None]


views_of = {}
for entry in cache:
    views_of.setdefault(entry["scene"], []).append(entry)
scores = {name: {r: [] for r in ("all", "object", "seen_table", "unseen_table", "backdrop")} for name in variants}
for scene_id, entries in views_of.items():
    meta = read_scene_meta(scene_dir(data, scene_id))
    cams = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_dir(data, scene_id), c)) for c in meta.source_cameras]
    per = {name: {r: [] for r in scores[name]} for name in variants}
    for e in entries:
        view = read_view(scene_dir(data, scene_id), cams[e["view"]])
        regions = pc.view_ceiling(sources, cams[e["view"]], view, 0.02).regions
        final = e["rgb"].reshape(-1, 3).double()
        mixed = e["found"] & e["seen"].any(0)
        plain = weighted_mean(e["colours"], e["seen"], e["cosine"], 0.0).double()
        base = (final - SHIPPED_SHARE * plain) / (1 - SHIPPED_SHARE)
        table = e["background"].reshape(-1) > 0.5
        one_view = e["seen"].sum(0) == 1
        for name, (k_t, s_t, k_o, s_o, s_one) in variants.items():
            mean = torch.where(table[:, None], weighted_mean(e["colours"], e["seen"], e["cosine"], k_t).double(),
                               weighted_mean(e["colours"], e["seen"], e["cosine"], k_o).double())
            share = torch.where(table, torch.tensor(s_t, dtype=torch.float64), torch.tensor(s_o, dtype=torch.float64))[:, None]
            if s_one is not None:
                share = torch.where(one_view[:, None], torch.tensor(s_one, dtype=torch.float64), share)
            rgb = torch.where(mixed[:, None], base + share * (mean - base), final).clamp(0, 1).numpy().reshape(*view.depth.shape, 3)
            per[name]["all"].append(psnr(torch.from_numpy(rgb), torch.from_numpy(view.rgb / 255.0)))
            for region, mask in regions.items():
                per[name][region].append(pc._region_psnr(rgb, view, mask))
    for name in variants:
        for region, values in per[name].items():
            scores[name][region].append(float(np.nanmean(values)))
scenes = len(views_of)
print(f"{scenes} val scenes ({next(iter(views_of))}..{list(views_of)[-1]}); variant = k_table,share_table,k_object,share_object "
      "(table: the rays rendered as the background slot); PSNR per image, then per scene")
base = dict(enumerate(scores["as shipped"]["all"]))
for name, values in scores.items():
    _, _, _, diff, error, higher = paired_difference(base, dict(enumerate(values["all"])))
    print(f"{name}: " + ", ".join(f"{r} {np.nanmean(v):.3f}" for r, v in values.items()) + f"; all {diff:+.3f} (se {error:.3f}, {higher} of {scenes} higher)")
