"""Session 61: where the shipped file's novel-view squared error lies, by region, from session58/cache_surface_mean.py's
caches (made on the shipped file with session 60's code): each region's share of the error, its share of the pixels, and
the PSNR (per image, then per scene) if that region alone were rendered exactly.
python THIS CACHE.pt [CACHE.pt ...]"""
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
import psnr_ceiling as pc
from slotlifter_node.data.format import read_scene_meta, read_view, scene_dir

data = Path("data/tabletop-64")
cache = [entry for path in sys.argv[1:] for entry in torch.load(path)]
regions_named = ("object", "seen_table", "unseen_table", "backdrop")
error_share = {r: [] for r in regions_named}
pixel_share = {r: [] for r in regions_named}
perfect = {r: [] for r in ("none",) + regions_named}
by_scene = {}
for e in cache:
    by_scene.setdefault(e["scene"], []).append(e)
for scene_id, entries in by_scene.items():
    meta = read_scene_meta(scene_dir(data, scene_id))
    cams = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_dir(data, scene_id), c)) for c in meta.source_cameras]
    psnrs = {r: [] for r in perfect}
    for e in entries:
        view = read_view(scene_dir(data, scene_id), cams[e["view"]])
        regions = pc.view_ceiling(sources, cams[e["view"]], view, 0.02).regions
        error = ((e["rgb"].reshape(*view.depth.shape, 3).double().numpy() - view.rgb / 255.0) ** 2).sum(-1)
        total = error.sum()
        for r in regions_named:
            error_share[r].append(error[regions[r]].sum() / total)
            pixel_share[r].append(regions[r].mean())
        for r in perfect:
            kept = error.copy()
            if r != "none":
                kept[regions[r]] = 0
            psnrs[r].append(-10 * np.log10(kept.mean() / 3))
    for r in perfect:
        perfect[r].append(np.mean(psnrs[r]))
print(f"{len(by_scene)} val scenes; novel views of the shipped file (session 60's code)")
for r in regions_named:
    print(f"{r}: {100 * np.mean(pixel_share[r]):.1f} % of pixels, {100 * np.mean(error_share[r]):.1f} % of the squared error "
          f"(mean per image); all {np.mean(perfect['none']):.3f} dB -> {np.mean(perfect[r]):.3f} with it exact")
