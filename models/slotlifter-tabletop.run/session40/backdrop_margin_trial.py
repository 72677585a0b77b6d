"""Session 40 trial: novel-view PSNR (all, and by region) with `decoder.backdrop_beyond_measured` at several margins,
from one render per view of the shipped file (the rule recolours after rendering, as the model does).
python THIS CKPT START STOP [confirm] (val scene indices; confirm: only the variants picked on 40-59)."""
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
import slotlifter_node.model.slotlifter as sl
from psnr_ceiling import ModelRenderer, view_ceiling
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.model.measured_depth import SurfaceSearch, beyond_measured, measured_bounds, measured_surface_distance
from slotlifter_node.training.evaluate import render_view
from slotlifter_node.training.metrics import psnr

probes = []
original = sl.backdrop_colour
def keep_probe(*args):
    probes.append(original(*args))
    return probes[-1]
sl.backdrop_colour = keep_probe

data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
assert renderer.model.config.decoder.backdrop_beyond_measured is None, "give a file with the rule off"
start, stop = int(sys.argv[2]), int(sys.argv[3])
ids = read_dataset_index(data).splits["val"]
# (margin, only where the surface search finds no measured surface near the rendered depth)
# and, third, only the height (z, up in the rig's world frame) compared with the box
margins = [None] + [(m, nf, False) for m, nf in ((0.05, False), (0.1, False), (0.17, False), (0.33, False), (0.0, True), (0.05, True), (0.1, True), (0.17, True))]
margins += [(0.0, True, True), (0.05, True, True)]
if len(sys.argv) > 4:  # the variants picked on scenes 40-59, to confirm on others
    margins = [None, (0.0, True, False), (0.05, True, False), (0.1, True, False), (0.0, True, True), (0.05, True, True)]


def beyond_measured_height(points, source, margin):
    low, high = measured_bounds(source)
    return ((points[..., 2] < low[:, None, 2] - margin) | (points[..., 2] > high[:, None, 2] + margin)) & (low <= high).all(dim=-1, keepdim=True)

regions_of_interest = ("all", "object", "seen_table", "unseen_table", "backdrop")
scene_scores = {m: {r: [] for r in regions_of_interest} for m in margins}
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    cameras = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_dir(data, ids[index]), c)) for c in meta.source_cameras]
    scene = renderer.dataset.full_scene(index)
    per_view = {m: {r: [] for r in regions_of_interest} for m in margins}
    with torch.no_grad():
        encoding = renderer.model.encode_scene(scene.source.batched())
        for view in (v for v in scene.views if v.role == "novel"):
            probes.clear()
            rays = view.target.rays(renderer.dataset.near, renderer.dataset.far)
            out = renderer.model.render_rays(encoding, rays, chunk_size=4096)
            probe = probes[-1][0]  # RGBA
            surface = rays.origins + rays.directions * out.depth[..., None]
            _, found = measured_surface_distance(rays.origins, rays.directions, out.depth, encoding.source, SurfaceSearch(), best_match=True)
            truth = read_view(scene_dir(data, ids[index]), cameras[view.name])
            target = torch.from_numpy(truth.rgb.reshape(-1, 3).astype(np.float64) / 255.0)
            regions = view_ceiling(sources, cameras[view.name], truth, 0.02).regions
            for margin in margins:
                rgb = out.rgb[0].double()
                if margin is not None:
                    test = beyond_measured_height if margin[2] else beyond_measured
                    outside = test(surface, encoding.source, margin[0]) & (~found if margin[1] else True)
                    share = outside[0, :, None].double() * float(probe[3])
                    rgb = torch.lerp(rgb, probe[:3].double().expand_as(rgb), share)
                per_view[margin]["all"].append(psnr(rgb, target))
                for name in regions_of_interest[1:]:
                    mask = torch.from_numpy(regions[name].reshape(-1))
                    if mask.sum() >= 20:
                        per_view[margin][name].append(psnr(rgb[mask], target[mask]))
    for margin in margins:
        for name, values in per_view[margin].items():
            if values:
                scene_scores[margin][name].append(float(np.mean(values)))
    print(ids[index], " ".join(f"{margin}:{np.mean(per_view[margin]['all']):.3f}" for margin in margins), flush=True)
print(f"mean over scenes {start}-{stop - 1} (per image, then per scene; a region's mean over the views that have 20 px of it):")
for margin in margins:
    print(f"margin {margin}: " + ", ".join(f"{name} {np.mean(v):.3f}" for name, v in scene_scores[margin].items()))
