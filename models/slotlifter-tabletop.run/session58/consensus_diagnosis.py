"""Session 58 diagnosis: on the table some source view sees, for the novel rays whose found surface (the file's own
`SlotLifter._measured_surface`, as its colour uses it) misses the true one by more than 0.01 model units: is a point
within 0.01 of the true surface a candidate of the search at all (on some view's measured surface, no view measured
it empty), and do more source views agree with it than with the point the search took? python THIS CKPT START STOP"""
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer, surface_points, view_ceiling
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.model.measured_depth import measured_free_space, measured_mismatch
from slotlifter_node.types import RenderOutput

data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
model = renderer.model
search = model.config.decoder.surface_search
start, stop = int(sys.argv[2]), int(sys.argv[3])
ids = read_dataset_index(data).splits["val"]
totals = {k: 0 for k in ("table_rays", "misses", "true_is_candidate", "true_more_views", "true_fewer_views", "same_views", "miss_bg")}
for index in range(start, stop):
    path = scene_dir(data, ids[index])
    meta = read_scene_meta(path)
    cameras = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(path, c)) for c in meta.source_cameras]
    scene = renderer.dataset.full_scene(index)
    with torch.no_grad():
        encoding = model.encode_scene(scene.source.batched())
        for view in (v for v in scene.views if v.role == "novel"):
            rays = view.target.rays(renderer.dataset.near, renderer.dataset.far)
            out = model.render_rays(encoding, rays, chunk_size=4096, with_colour=False)
            distance, found = model._measured_surface(rays, out, encoding.source)
            truth = read_view(path, cameras[view.name])
            points = torch.from_numpy(meta.scene_box.points_to_model(surface_points(cameras[view.name], truth.depth))).float()
            true_distance = ((points - rays.origins[0]) * rays.directions[0]).sum(dim=-1)
            table = torch.from_numpy(view_ceiling(sources, cameras[view.name], truth, 0.02).regions["seen_table"].reshape(-1)) & true_distance.isfinite()
            miss = table & (~found[0] | ((distance[0] - true_distance).abs() > 0.01))
            idx = miss.nonzero()[:, 0]
            totals["table_rays"] += int(table.sum()); totals["misses"] += len(idx)
            totals["miss_bg"] += int((out.slot_probs[0, idx, 0] > 0.5).sum())
            if not len(idx):
                continue
            o, d = rays.origins[:, idx], rays.directions[:, idx]
            offsets = torch.arange(-0.01, 0.01 + search.step / 2, search.step)
            near_true = (true_distance[idx][:, None] + offsets).clamp_min(0)  # [M, S]
            def agree(dist):  # dist [M, S] -> views agreeing [M, S], candidate [M, S]
                pts = (o[0][:, None] + d[0][:, None] * dist[..., None]).reshape(1, -1, 3)
                mismatch = measured_mismatch(pts, encoding.source, depth_edge=search.depth_edge)[1][0]  # [V, M*S]
                count = (mismatch < search.tolerance).sum(0)
                free = measured_free_space(pts, encoding.source, search.free_space_margin, search.free_space_neighbourhood)[0]
                return count.reshape(dist.shape), ((count > 0) & ~free).reshape(dist.shape)
            count_true, cand_true = agree(near_true)
            count_pick, _ = agree(distance[0, idx][:, None])
            is_cand = cand_true.any(1)
            best_true = count_true.masked_fill(~cand_true, -1).amax(1)
            totals["true_is_candidate"] += int(is_cand.sum())
            totals["true_more_views"] += int((is_cand & (best_true > count_pick[:, 0])).sum())
            totals["true_fewer_views"] += int((is_cand & (best_true < count_pick[:, 0])).sum())
            totals["same_views"] += int((is_cand & (best_true == count_pick[:, 0])).sum())
    print(ids[index], totals, flush=True)
