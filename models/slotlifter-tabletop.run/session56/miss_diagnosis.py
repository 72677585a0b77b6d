"""Session 56 diagnosis: where the shipped search's surface (decoder.surface_search, best match, as the colour uses it)
misses the novel view's true surface on the table some source view sees, and how much of the seen table's squared
colour error those rays hold. A miss: more than 0.01 model units from the true distance along the ray. "At a
silhouette": the true depth spans more than 0.1 over the pixel's 3x3 neighbourhood in the novel view.
python THIS CKPT START STOP (val scene indices)."""
import sys
from pathlib import Path
import numpy as np
import torch
import torch.nn.functional as F
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer, surface_points, view_ceiling
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.model.measured_depth import measured_surface_distance
from slotlifter_node.training.evaluate import render_view

data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
search = renderer.model.config.decoder.surface_search
start, stop = int(sys.argv[2]), int(sys.argv[3])
ids = read_dataset_index(data).splits["val"]
totals = {key: 0.0 for key in ("rays", "misses", "front", "silhouette", "silhouette_misses", "not_found", "error", "miss_error")}
for index in range(start, stop):
    scene_path = scene_dir(data, ids[index])
    meta = read_scene_meta(scene_path)
    cameras = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_path, c)) for c in meta.source_cameras]
    scene = renderer.dataset.full_scene(index)
    with torch.no_grad():
        encoding = renderer.model.encode_scene(scene.source.batched())
        for view in (v for v in scene.views if v.role == "novel"):
            rays = view.target.rays(renderer.dataset.near, renderer.dataset.far)
            prediction = render_view(renderer.model, encoding, view, renderer.dataset.near, renderer.dataset.far, 4096)
            rendered = torch.from_numpy(np.asarray(prediction.depth, dtype=np.float32).reshape(1, -1))
            distance, found = measured_surface_distance(rays.origins, rays.directions, rendered, encoding.source, search, best_match=True)
            truth = read_view(scene_path, cameras[view.name])
            points = torch.from_numpy(meta.scene_box.points_to_model(surface_points(cameras[view.name], truth.depth))).float()
            true_distance = ((points - rays.origins[0]) * rays.directions[0]).sum(dim=-1)
            regions = dict(view_ceiling(sources, cameras[view.name], truth, 0.02).regions)
            table = torch.from_numpy(regions["seen_table"].reshape(-1)) & true_distance.isfinite()
            z = torch.from_numpy(np.nan_to_num(truth.depth, nan=1e3).astype(np.float32))[None, None]
            span = meta.scene_box.distance_to_model((F.max_pool2d(z, 3, 1, 1) + F.max_pool2d(-z, 3, 1, 1)).reshape(-1))
            silhouette = span > 0.1
            offset = distance[0] - true_distance
            miss = table & (~found[0] | (offset.abs() > 0.01))
            target = torch.from_numpy(truth.rgb.reshape(-1, 3).astype(np.float32) / 255.0)
            error = ((torch.from_numpy(np.asarray(prediction.rgb, dtype=np.float32).reshape(-1, 3)) - target) ** 2).sum(-1)
            totals["rays"] += int(table.sum())
            totals["misses"] += int(miss.sum())
            totals["not_found"] += int((table & ~found[0]).sum())
            totals["front"] += int((miss & found[0] & (offset < 0)).sum())
            totals["silhouette"] += int((table & silhouette).sum())
            totals["silhouette_misses"] += int((miss & silhouette).sum())
            totals["error"] += float(error[table].sum())
            totals["miss_error"] += float(error[miss].sum())
    print(ids[index], {k: round(v, 1) for k, v in totals.items()}, flush=True)
t = totals
print(f"seen table, val {start}-{stop - 1}: {t['rays']:.0f} rays; misses {t['misses'] / t['rays']:.3f} of them "
      f"({t['not_found'] / t['rays']:.3f} not found, {t['front'] / max(t['misses'], 1):.2f} of the misses in front); "
      f"{t['silhouette'] / t['rays']:.3f} of the rays at a silhouette, {t['silhouette_misses'] / max(t['misses'], 1):.2f} of the misses there; "
      f"the misses hold {t['miss_error'] / t['error']:.2f} of the seen table's squared error")
