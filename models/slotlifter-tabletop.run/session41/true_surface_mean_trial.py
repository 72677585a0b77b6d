"""Session 41 diagnosis: is the searched surface or the mean itself what keeps the plain mean of the source pixels
(`decoder.surface_source_mean`) below the ceiling on the table? Per region, the novel-view PSNR of the shipped file,
of the mean read at the searched surface and at the true surface (the view's ground-truth depth), and of the 0.3 mix
at each; and the searched surface's distance from the true one on the rays the search found.
python THIS CKPT START STOP [TOLERANCE STEP] (val scene indices; a file without decoder.surface_source_mean, session
40's; TOLERANCE STEP: the search's, for the searched surface here, the defaults' otherwise; the decoder's own colour
keeps the model's search)."""
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer, surface_points, view_ceiling
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.model.measured_depth import SurfaceSearch, mean_source_colour, measured_surface_distance
from slotlifter_node.training.metrics import psnr

data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
assert renderer.model.config.decoder.surface_source_mean is None, "give a file without decoder.surface_source_mean (session 40's)"
start, stop = int(sys.argv[2]), int(sys.argv[3])
search = SurfaceSearch(tolerance=float(sys.argv[4]), step=float(sys.argv[5])) if len(sys.argv) > 5 else SurfaceSearch()
print(search)
ids = read_dataset_index(data).splits["val"]
variants = ("model", "mean at searched", "mean at true", "mix at searched", "mix at true")
# seen_table split further: the found rays whose searched surface lies within 0.01 of the true one, and beyond
regions_of_interest = ("object", "seen_table", "seen_table_close", "seen_table_far")
scores = {(v, r): [] for v in variants for r in regions_of_interest}
offsets = {r: [] for r in regions_of_interest}
agreement = SurfaceSearch().agreement
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    cameras = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_dir(data, ids[index]), c)) for c in meta.source_cameras]
    scene = renderer.dataset.full_scene(index)
    per_view = {key: [] for key in scores}
    with torch.no_grad():
        encoding = renderer.model.encode_scene(scene.source.batched())
        for view in (v for v in scene.views if v.role == "novel"):
            rays = view.target.rays(renderer.dataset.near, renderer.dataset.far)
            out = renderer.model.render_rays(encoding, rays, chunk_size=4096)
            distance, found = measured_surface_distance(rays.origins, rays.directions, out.depth, encoding.source, search, best_match=True)
            truth = read_view(scene_dir(data, ids[index]), cameras[view.name])
            true_points = torch.from_numpy(meta.scene_box.points_to_model(surface_points(cameras[view.name], truth.depth))).float()[None]
            searched_points = rays.origins + rays.directions * distance[..., None]
            has_truth = ~true_points.isnan().any(dim=-1)
            true_distance = ((true_points - rays.origins) * rays.directions).sum(dim=-1)
            model_rgb = out.rgb[0].double().clamp(0, 1)
            rgb = {"model": model_rgb}
            for where, points in (("searched", searched_points), ("true", torch.nan_to_num(true_points))):
                mean, seen = mean_source_colour(points, encoding.source, agreement)
                use = (found & seen & has_truth)[0, :, None]
                rgb[f"mean at {where}"] = torch.where(use, mean[0].double(), model_rgb)
                rgb[f"mix at {where}"] = torch.where(use, torch.lerp(model_rgb, mean[0].double(), 0.3), model_rgb)
            target = torch.from_numpy(truth.rgb.reshape(-1, 3).astype(np.float64) / 255.0)
            regions = dict(view_ceiling(sources, cameras[view.name], truth, 0.02).regions)
            offset = (distance[0] - true_distance[0]).abs().numpy().reshape(regions["seen_table"].shape)
            hit = (found[0] & has_truth[0]).numpy().reshape(offset.shape)
            regions["seen_table_close"] = regions["seen_table"] & hit & (offset <= 0.01)
            regions["seen_table_far"] = regions["seen_table"] & hit & (offset > 0.01)
            for name in regions_of_interest:
                mask = torch.from_numpy(regions[name].reshape(-1))
                if mask.sum() < 20:
                    continue
                for variant in variants:
                    per_view[(variant, name)].append(psnr(rgb[variant][mask], target[mask]))
                hit = mask & found[0] & has_truth[0]
                offsets[name].append((distance[0] - true_distance[0])[hit].abs().numpy())
    for key, values in per_view.items():
        if values:
            scores[key].append(float(np.mean(values)))
    print(ids[index], " ".join(f"{v}/{r}:{np.mean(per_view[(v, r)]):.2f}" for v in variants for r in regions_of_interest if per_view[(v, r)]), flush=True)
print(f"mean over scenes {start}-{stop - 1} (per image, then per scene):")
for name in regions_of_interest:
    print(name + ": " + ", ".join(f"{v} {np.mean(scores[(v, name)]):.3f}" for v in variants) + f" ({len(scores[('model', name)])} scenes)")
    gap = np.concatenate(offsets[name])
    print(f"  searched minus true surface, |distance| on the found rays (model units): median {np.median(gap):.4f}, "
          f"90th percentile {np.percentile(gap, 90):.4f}, share over 0.03 {np.mean(gap > 0.03):.3f}")
