"""Session 61: on the seen table within 1.5 px of an object (ground truth of the novel view), which rays crossed a
source view's depth mesh and where the colour's surface lies against the true one (the shipped file, session 60's code).
python THIS START STOP  (val scene indices)"""
import sys
from pathlib import Path
import cv2, numpy as np, torch
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer
import psnr_ceiling as pc
import slotlifter_node.model.slotlifter as sl
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.training.evaluate import render_view
data = Path("data/tabletop-64")
renderer = ModelRenderer(Path("models/slotlifter-tabletop.pt"), data, "val")
model = renderer.model
rec = {}
orig_cross = sl.mesh_crossing
def cross(*a):
    d, c = orig_cross(*a); rec.setdefault("crossed", []).append(c[0]); return d, c
orig_surface = sl.SlotLifter._measured_surface
def surf(self, rays, rendered, source):
    d, f = orig_surface(self, rays, rendered, source); rec.setdefault("dist", []).append(d[0]); return d, f
sl.mesh_crossing = cross; sl.SlotLifter._measured_surface = surf
ids = read_dataset_index(data).splits["val"]
# why: the mesh crossing (sessions 59-60) should find the table there; a surface in front is a skirt or the object
stats = {"crossed": 0, "not crossed": 0}; errs = {"crossed": [], "not crossed": []}; off = {"crossed": [], "not crossed": []}
for index in range(int(sys.argv[1]), int(sys.argv[2])):
    meta = read_scene_meta(scene_dir(data, ids[index])); cams = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_dir(data, ids[index]), c)) for c in meta.source_cameras]
    scene = renderer.dataset.full_scene(index)
    with torch.no_grad():
        enc = model.encode_scene(scene.source.batched())
        for view in (v for v in scene.views if v.role == "novel"):
            rec.clear()
            p = render_view(model, enc, view, renderer.dataset.near, renderer.dataset.far, 4096)
            crossed = torch.cat(rec["crossed"]).numpy(); dist = torch.cat(rec["dist"]).numpy()
            gt = read_view(scene_dir(data, ids[index]), cams[view.name])
            ce = pc.view_ceiling(sources, cams[view.name], gt, 0.02)
            distance = cv2.distanceTransform((gt.instance == 0).astype(np.uint8), cv2.DIST_L2, 5)
            near = (ce.regions["seen_table"] & (distance <= 1.5)).reshape(-1)
            true = view.target.depth.numpy().reshape(-1)
            e = ((p.rgb.reshape(-1, 3) - gt.rgb.reshape(-1, 3) / 255.0) ** 2).sum(-1)
            for k, m in (("crossed", near & crossed), ("not crossed", near & ~crossed)):
                stats[k] += int(m.sum()); errs[k] += list(e[m]); off[k] += list(dist[m] - true[m])
for k in stats:
    o = np.array(off[k]); print(k, stats[k], "pooled PSNR", -10 * np.log10(np.mean(errs[k]) / 3), "found in front by >0.01:", np.mean(o < -0.01), "behind >0.01:", np.mean(o > 0.01))
