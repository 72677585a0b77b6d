"""Session 61: tools/psnr_ceiling.py's ceiling (plain mean of the source colours at the true surface) with the source
images read by other interpolations than bilinear (cv2.remap's flag; depth still nearest), by region. Data only.
python THIS SPLIT START STOP"""
import sys
from pathlib import Path
import cv2
import numpy as np
import torch
sys.path.insert(0, "tools")
import psnr_ceiling as pc
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.training.metrics import psnr

data = Path("data/tabletop-64")
split, start, stop = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
modes = {"linear": cv2.INTER_LINEAR, "cubic": cv2.INTER_CUBIC, "lanczos": cv2.INTER_LANCZOS4, "nearest": cv2.INTER_NEAREST}
remap = cv2.remap
scores = {m: {"all": [], "seen_table": [], "object": []} for m in modes}
for sid in read_dataset_index(data).splits[split][start:stop]:
    meta = read_scene_meta(scene_dir(data, sid))
    views = {c.name: (c, read_view(scene_dir(data, sid), c)) for c in meta.cameras}
    sources = [views[c.name] for c in meta.source_cameras]
    for mode, flag in modes.items():
        # colour reads only: the depth read (INTER_NEAREST) is left as it is
        cv2.remap = lambda src, mx, my, interp, **kw: remap(src, mx, my, flag if interp == cv2.INTER_LINEAR else interp, **kw)
        per = {r: [] for r in scores[mode]}
        for cam, role in zip(meta.cameras, meta.roles):
            if role != "novel":
                continue
            view = views[cam.name][1]
            ceiling = pc.view_ceiling(sources, cam, view, 0.02)
            per["all"].append(ceiling.psnr)
            for region in ("seen_table", "object"):
                per[region].append(pc._region_psnr(np.clip(ceiling.estimate, 0, 1), view, ceiling.regions[region]))
        cv2.remap = remap
        for region, values in per.items():
            scores[mode][region].append(float(np.nanmean(values)))
base = np.array(scores["linear"]["all"])
for mode, s in scores.items():
    d = np.array(s["all"]) - base
    print(f"{mode}: all {np.mean(s['all']):.3f} ({d.mean():+.3f}, se {d.std(ddof=1) / np.sqrt(len(d)):.3f}), seen table {np.nanmean(s['seen_table']):.3f}, objects {np.nanmean(s['object']):.3f}")
