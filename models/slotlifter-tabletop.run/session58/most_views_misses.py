"""Session 58 diagnosis: on the seen table's rays the model renders as background (val scenes), how many miss the true
surface by more than 0.01 with the shipped background search and with it taking the candidates the most views agree
with (SurfaceSearch.most_views of commit 5f2062c, loaded from that commit's measured_depth.py at PATH).
python THIS CKPT START STOP PATH"""
import dataclasses
import importlib.util
import sys
from pathlib import Path
from types import SimpleNamespace
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer, surface_points, view_ceiling
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.model.measured_depth import measured_surface_distance

spec = importlib.util.spec_from_file_location("md_most", sys.argv[4]); md_most = importlib.util.module_from_spec(spec); spec.loader.exec_module(md_most)
data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
model = renderer.model
search = dataclasses.replace(model.config.decoder.surface_search, free_space_neighbourhood=2)
ids = read_dataset_index(data).splits["val"]
totals = {k: 0 for k in ("bg_table_rays", "found_shipped", "miss_shipped", "found_most", "miss_most", "changed", "changed_fixed", "changed_broken")}
for index in range(int(sys.argv[2]), int(sys.argv[3])):
    path = scene_dir(data, ids[index]); meta = read_scene_meta(path)
    cameras = {c.name: c for c in meta.cameras}; sources = [(c, read_view(path, c)) for c in meta.source_cameras]
    scene = renderer.dataset.full_scene(index)
    with torch.no_grad():
        encoding = model.encode_scene(scene.source.batched())
        for view in (v for v in scene.views if v.role == "novel"):
            rays = view.target.rays(renderer.dataset.near, renderer.dataset.far)
            out = model.render_rays(encoding, rays, chunk_size=4096, with_colour=False)
            truth = read_view(path, cameras[view.name])
            points = torch.from_numpy(meta.scene_box.points_to_model(surface_points(cameras[view.name], truth.depth))).float()
            true_distance = ((points - rays.origins[0]) * rays.directions[0]).sum(dim=-1)
            table = torch.from_numpy(view_ceiling(sources, cameras[view.name], truth, 0.02).regions["seen_table"].reshape(-1)) & true_distance.isfinite()
            rays_of = (table & (out.slot_probs[0, :, 0] > 0.5)).nonzero()[:, 0]
            o, d, r = rays.origins[:, rays_of], rays.directions[:, rays_of], out.depth[:, rays_of]
            shipped, found_s = measured_surface_distance(o, d, r, encoding.source, search, best_match=True)
            most_search = SimpleNamespace(**{f: getattr(search, f) for f in search.__dataclass_fields__}, most_views=True)  # the old code reads fields only
            most, found_m = md_most.measured_surface_distance(o, d, r, encoding.source, most_search, best_match=True)
            truth_d = true_distance[rays_of]
            miss_s = ~found_s[0] | ((shipped[0] - truth_d).abs() > 0.01)
            miss_m = ~found_m[0] | ((most[0] - truth_d).abs() > 0.01)
            changed = (shipped[0] - most[0]).abs() > 1e-6
            totals["bg_table_rays"] += len(rays_of); totals["found_shipped"] += int(found_s.sum()); totals["found_most"] += int(found_m.sum())
            totals["miss_shipped"] += int(miss_s.sum()); totals["miss_most"] += int(miss_m.sum()); totals["changed"] += int(changed.sum())
            totals["changed_fixed"] += int((changed & miss_s & ~miss_m).sum()); totals["changed_broken"] += int((changed & ~miss_s & miss_m).sum())
    print(ids[index], totals, flush=True)
