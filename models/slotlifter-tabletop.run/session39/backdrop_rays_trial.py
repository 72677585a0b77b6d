"""Session 39 trial: rendered depth / opacity of novel-view backdrop rays. python THIS CKPT NSCENES (val)."""
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.training.evaluate import render_view

data = Path("data/tabletop-64")
r = ModelRenderer(Path(sys.argv[1]), data, "val")
ids = read_dataset_index(data).splits["val"][:int(sys.argv[2])]
for i, sid in enumerate(ids):
    meta = read_scene_meta(scene_dir(data, sid))
    scene = r.dataset.full_scene(i)
    with torch.no_grad():
        enc = r.model.encode_scene(scene.source.batched())
        for view in (v for v in scene.views if v.role == "novel"):
            cam = {c.name: c for c in meta.cameras}[view.name]
            gt = read_view(scene_dir(data, sid), cam)
            b = np.isnan(gt.depth)
            if b.sum() < 50:
                continue
            rays = view.target.rays(r.dataset.near, r.dataset.far)
            out = r.model.render_rays(enc, rays, chunk_size=4096)
            d = out.depth[0].numpy().reshape(b.shape); o = out.opacity[0].numpy().reshape(b.shape)
            far = float(rays.far[0, 0])
            print(sid, view.name, "far", round(far, 2), "backdrop: depth/far p10/50/90", np.round(np.percentile(d[b] / far, [10, 50, 90]), 3),
                  "opacity p10/50/90", np.round(np.percentile(o[b], [10, 50, 90]), 3), "| table: depth/far p50", round(float(np.median(d[~b] / far)), 3), "max", round(float(np.percentile(d[~b]/far, 99)),3))
