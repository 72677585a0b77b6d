"""Session 61: the seen table's squared error in the shipped file's novel views by distance (pixels) to the nearest
object pixel of the view's ground truth, from cache_bicubic.py's (or session58/cache_surface_mean.py's) caches, beside
tools/psnr_ceiling.py's ceiling (the plain mean of the source colours at the true surface) on the same pixels.
python THIS CACHE.pt [CACHE.pt ...]"""
import sys
from pathlib import Path
import cv2
import numpy as np
import torch
sys.path.insert(0, "tools")
import psnr_ceiling as pc
from slotlifter_node.data.format import read_scene_meta, read_view, scene_dir

data = Path("data/tabletop-64")
cache = [entry for path in sys.argv[1:] for entry in torch.load(path)]
buckets = [(0, 1.5), (1.5, 2.5), (2.5, 3.5), (3.5, 6.5), (6.5, 1e9)]
error_sum, ceiling_sum, pixels = np.zeros(len(buckets)), np.zeros(len(buckets)), np.zeros(len(buckets))
total_error = 0.0
for e in cache:
    meta = read_scene_meta(scene_dir(data, e["scene"]))
    cams = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_dir(data, e["scene"]), c)) for c in meta.source_cameras]
    view = read_view(scene_dir(data, e["scene"]), cams[e["view"]])
    ceiling = pc.view_ceiling(sources, cams[e["view"]], view, 0.02)
    table = ceiling.regions["seen_table"]
    ceiling_error = ((np.clip(ceiling.estimate, 0, 1) - view.rgb / 255.0) ** 2).sum(-1)
    distance = cv2.distanceTransform((view.instance == 0).astype(np.uint8), cv2.DIST_L2, 5)
    error = ((e["rgb"].reshape(*view.depth.shape, 3).double().numpy() - view.rgb / 255.0) ** 2).sum(-1)
    total_error += error.sum()
    for i, (low, high) in enumerate(buckets):
        mask = table & (distance > low) & (distance <= high)
        error_sum[i] += error[mask].sum()
        ceiling_sum[i] += ceiling_error[mask].sum()
        pixels[i] += mask.sum()
print(f"{len(cache)} novel views; the seen table by distance to the nearest object pixel")
for (low, high), err, ceiling_err, count in zip(buckets, error_sum, ceiling_sum, pixels):
    print(f"({low}, {high}] px: {100 * count / pixels.sum():.1f} % of its pixels, {100 * err / total_error:.1f} % of all squared error, "
          f"PSNR {-10 * np.log10(err / count / 3):.2f} dB pooled (the ceiling {-10 * np.log10(ceiling_err / count / 3):.2f})")
