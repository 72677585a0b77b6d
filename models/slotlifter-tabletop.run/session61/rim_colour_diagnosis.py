"""Session 61: the seen table within 1.5 px of an object (novel views, ground truth): of its pixels with squared error
over 0.01, how many the shipped file paints nearer the nearest object pixel's true colour than the table's, and the
background slot's rendered probability there. python THIS CACHE.pt [CACHE.pt ...] (cache_bicubic.py's)"""
import sys
from pathlib import Path
import cv2, numpy as np, torch
sys.path.insert(0, "tools")
import psnr_ceiling as pc
from slotlifter_node.data.format import read_scene_meta, read_view, scene_dir
data = Path("data/tabletop-64")
cache = [entry for path in sys.argv[1:] for entry in torch.load(path)]
like_obj = like_table = 0; err_obj = err_tab = 0.0; n = 0; bg_prob_obj = []
for e in cache:
    meta = read_scene_meta(scene_dir(data, e["scene"])); cams = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_dir(data, e["scene"]), c)) for c in meta.source_cameras]
    view = read_view(scene_dir(data, e["scene"]), cams[e["view"]])
    ce = pc.view_ceiling(sources, cams[e["view"]], view, 0.02)
    objmask = (view.instance > 0).astype(np.uint8)
    distance, labels = cv2.distanceTransformWithLabels(1 - objmask, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
    # colour of the nearest object pixel
    if not objmask.any():
        continue
    # DIST_LABEL_PIXEL labels each object pixel 1, 2, ... in scan order; every pixel gets its nearest one's label
    flat_idx = np.flatnonzero(objmask.reshape(-1) == 1)
    near_rgb = (view.rgb.reshape(-1, 3) / 255.0)[flat_idx[labels.reshape(-1) - 1]]
    near = (ce.regions["seen_table"] & (distance <= 1.5)).reshape(-1)
    model = e["rgb"].reshape(-1, 3).numpy(); gt = view.rgb.reshape(-1, 3) / 255.0
    d_gt = ((model - gt) ** 2).sum(-1); d_obj = ((model - near_rgb) ** 2).sum(-1)
    bad = near & (d_gt > 0.01)
    like_obj += int((bad & (d_obj < d_gt)).sum()); like_table += int((bad & (d_obj >= d_gt)).sum())
    err_obj += float(d_gt[bad & (d_obj < d_gt)].sum()); err_tab += float(d_gt[bad & (d_obj >= d_gt)].sum())
    bg = e["background"].reshape(-1).numpy()
    bg_prob_obj += list(bg[bad & (d_obj < d_gt)])
    n += int(near.sum())
print(f"near-rim seen-table pixels {n}; with error > 0.01: nearer the object's colour {like_obj} (error {err_obj:.1f}), nearer the table's {like_table} (error {err_tab:.1f})")
print("rendered background prob on the object-coloured ones: mean", np.mean(bg_prob_obj), "share < 0.5:", np.mean(np.array(bg_prob_obj) < 0.5))
