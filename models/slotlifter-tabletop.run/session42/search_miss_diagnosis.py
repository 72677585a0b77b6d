"""Session 42 diagnosis: why does the measured-surface search miss the true surface on the table some source sees?
On the found rays of that region, the signed offset of the searched surface from the true one (the view's ground-truth
depth; negative: in front), and whether the source view that matched best sampled its depth across a discontinuity
(the 3x3 neighbourhood of its pixel spans more than EDGE of depth: bilinear sampling there yields depths between the
near and the far surface, surfaces in the air).
python THIS CKPT START STOP [EDGE [NAME=VALUE ...]] (val scene indices; NAME=VALUE: SurfaceSearch settings for the
search, e.g. refine=1 depth_edge=0.05)."""
import sys
from pathlib import Path
import numpy as np
import torch
import torch.nn.functional as F
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer, surface_points, view_ceiling
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.model.measured_depth import SurfaceSearch, measured_mismatch, measured_surface_distance

data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
start, stop = int(sys.argv[2]), int(sys.argv[3])
edge = float(sys.argv[4]) if len(sys.argv) > 4 else 0.05
ids = read_dataset_index(data).splits["val"]
settings = {k: (bool(int(v)) if k == "refine" else float(v)) for k, v in (a.split("=") for a in sys.argv[5:])}
search = SurfaceSearch(**settings)
print(search)
offsets, at_edge = [], []
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    cameras = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_dir(data, ids[index]), c)) for c in meta.source_cameras]
    scene = renderer.dataset.full_scene(index)
    with torch.no_grad():
        encoding = renderer.model.encode_scene(scene.source.batched())
        depth = encoding.source.depth  # [B, V, h, w]
        filled = torch.nan_to_num(depth, nan=1e3)
        span = F.max_pool2d(filled, 3, 1, 1) + F.max_pool2d(-filled, 3, 1, 1)  # [B, V, h, w] max - min
        for view in (v for v in scene.views if v.role == "novel"):
            rays = view.target.rays(renderer.dataset.near, renderer.dataset.far)
            out = renderer.model.render_rays(encoding, rays, chunk_size=4096)
            distance, found = measured_surface_distance(rays.origins, rays.directions, out.depth, encoding.source, search, best_match=True)
            truth = read_view(scene_dir(data, ids[index]), cameras[view.name])
            true_points = torch.from_numpy(meta.scene_box.points_to_model(surface_points(cameras[view.name], truth.depth))).float()[None]
            true_distance = ((true_points - rays.origins) * rays.directions).sum(dim=-1)
            points = rays.origins + rays.directions * distance[..., None]
            (spans,), mismatch = measured_mismatch(points, encoding.source, [span[:, :, None]])  # [1, V, R, 1], [1, V, R]
            best = mismatch.argmin(dim=1)  # [1, R]
            best_span = spans[..., 0].gather(1, best[:, None])[:, 0]  # [1, R]
            regions = view_ceiling(sources, cameras[view.name], truth, 0.02).regions
            mask = torch.from_numpy(regions["seen_table"].reshape(-1)) & found[0] & ~true_distance[0].isnan()
            offsets.append((distance[0] - true_distance[0])[mask].numpy())
            at_edge.append((best_span[0] > edge)[mask].numpy())
    print(ids[index], flush=True)
offset, edge_hit = np.concatenate(offsets), np.concatenate(at_edge)
far = np.abs(offset) > 0.01
print(f"seen-table found rays, val {start}-{stop - 1}: {len(offset)}; off by more than 0.01: {far.mean():.3f} "
      f"(in front {np.mean(offset < -0.01):.3f}, behind {np.mean(offset > 0.01):.3f})")
print(f"best view's depth spans > {edge} around the found point: close rays {edge_hit[~far].mean():.3f}, far rays {edge_hit[far].mean():.3f}")
print(f"|offset| median {np.median(np.abs(offset)):.4f}, 90th percentile {np.percentile(np.abs(offset), 90):.4f}")
for name, sel in (("in front", offset < -0.01), ("behind", offset > 0.01)):
    print(f"  {name}: at an edge {edge_hit[sel].mean():.3f}; |offset| median {np.median(np.abs(offset[sel])):.4f}")
