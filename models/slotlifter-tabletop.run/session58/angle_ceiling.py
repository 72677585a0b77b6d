"""Session 58: tools/psnr_ceiling.py's ceiling (source colours at the true surface) with each source pixel weighed by
exp(k (c - c_best)), c the cosine between the novel ray and the source's ray to the point, per k. python THIS SPLIT START STOP"""
import sys
import numpy as np, torch
from pathlib import Path
sys.path.insert(0, "tools")
import psnr_ceiling as pc
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.training.metrics import psnr

data = Path("data/tabletop-64")
split, start, stop = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
powers = [0, 2, 4, 8, 16, 32]
ids = read_dataset_index(data).splits[split][start:stop]
res = {p: [] for p in powers}; res_obj = {p: [] for p in powers}
for sid in ids:
    meta = read_scene_meta(scene_dir(data, sid))
    views = {c.name: (c, read_view(scene_dir(data, sid), c)) for c in meta.cameras}
    sources = [views[c.name] for c in meta.source_cameras]
    per = {p: [] for p in powers}; per_o = {p: [] for p in powers}
    for cam, role in zip(meta.cameras, meta.roles):
        if role != "novel": continue
        view = views[cam.name][1]
        pts = pc.surface_points(cam, view.depth)
        centre = cam.cam_to_world[:3, 3]
        d_novel = pts - centre; d_novel /= np.linalg.norm(d_novel, axis=1, keepdims=True)
        cols, vis, cos = [], [], []
        for sc, sv in sources:
            c, v = pc.reprojected_colours(pts, sc, sv, 0.02)
            ds = pts - sc.cam_to_world[:3, 3]; ds /= np.linalg.norm(ds, axis=1, keepdims=True)
            cols.append(c); vis.append(v); cos.append(np.nan_to_num((ds * d_novel).sum(1)))
        cols, vis, cos = np.stack(cols), np.stack(vis), np.stack(cos)
        target = view.rgb.reshape(-1, 3) / 255.0
        base = pc.view_ceiling(sources, cam, view, 0.02).estimate.reshape(-1, 3)
        seen = vis.any(0)
        obj = view.instance.reshape(-1) > 0
        for p in powers:
            if p >= 1e8:
                w = np.where(vis, cos, -np.inf); w = (w == w.max(0, keepdims=True)) & vis
                w = w.astype(float)
            else:
                w = vis * np.exp(p * (cos - np.where(vis, cos, -np.inf).max(0, keepdims=True).clip(-1, 1)))
            est = (w[..., None] * cols).sum(0) / np.maximum(w.sum(0), 1e-12)[:, None]
            est = np.where(seen[:, None], est, base)
            per[p].append(psnr(torch.from_numpy(est), torch.from_numpy(target)))
            m = obj & seen
            per_o[p].append(psnr(torch.from_numpy(est[m]), torch.from_numpy(target[m])) if m.any() else np.nan)
    for p in powers:
        res[p].append(np.mean(per[p])); res_obj[p].append(np.nanmean(per_o[p]))
for p in powers:
    d = np.array(res[p]) - np.array(res[0])
    print(f"power {p:g}: all {np.mean(res[p]):.3f} (vs mean {d.mean():+.3f}, se {d.std(ddof=1)/np.sqrt(len(d)):.3f}), seen objects {np.nanmean(res_obj[p]):.3f}")
