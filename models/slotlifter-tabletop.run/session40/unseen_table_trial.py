"""Session 40 trial: where the shipped file loses the table no source view sees, and whether painting the unseen
fill's colour (the probe's background-slot colour) on the rays whose rendered surface no source view sees fixes it.
python THIS CKPT START STOP (val scene indices; a file with backdrop_beyond_measured on)."""
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
import slotlifter_node.model.slotlifter as sl
from psnr_ceiling import ModelRenderer, view_ceiling
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.model.lifting import sample_maps
from slotlifter_node.model.measured_depth import SurfaceSearch, beyond_measured, measured_surface_distance
from slotlifter_node.training.metrics import psnr

probes = []
original = sl.background_slot_colour
def keep_fill(*args):
    probes.append(original(*args))
    return probes[-1]
sl.background_slot_colour = keep_fill

data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
margin = renderer.model.config.decoder.backdrop_beyond_measured
assert margin is not None
start, stop = int(sys.argv[2]), int(sys.argv[3])
ids = read_dataset_index(data).splits["val"]
variants = ("as shipped", "fill where no source sees the rendered surface, none found", "fill where no source sees it")
regions_of_interest = ("all", "unseen_table", "seen_table", "object", "backdrop")
scores = {v: {r: [] for r in regions_of_interest} for v in variants}
counts = {}
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    cameras = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_dir(data, ids[index]), c)) for c in meta.source_cameras]
    scene = renderer.dataset.full_scene(index)
    per_view = {v: {r: [] for r in regions_of_interest} for v in variants}
    with torch.no_grad():
        encoding = renderer.model.encode_scene(scene.source.batched())
        for view in (v for v in scene.views if v.role == "novel"):
            probes.clear()
            rays = view.target.rays(renderer.dataset.near, renderer.dataset.far)
            out = renderer.model.render_rays(encoding, rays, chunk_size=4096)
            fill = probes[-1][0]
            surface = rays.origins + rays.directions * out.depth[..., None]
            _, found = measured_surface_distance(rays.origins, rays.directions, out.depth, encoding.source, SurfaceSearch(), best_match=True)
            _, visible, _ = sample_maps(surface, encoding.source, [])
            unseen = ~visible.any(dim=1) & ~beyond_measured(surface, encoding.source, margin)
            truth = read_view(scene_dir(data, ids[index]), cameras[view.name])
            target = torch.from_numpy(truth.rgb.reshape(-1, 3).astype(np.float64) / 255.0)
            regions = view_ceiling(sources, cameras[view.name], truth, 0.02).regions
            table = torch.from_numpy(regions["unseen_table"].reshape(-1))
            for name, mask in (("unseen_table", table), ("other", ~table)):
                n, f, u = counts.get(name, (0, 0, 0))
                counts[name] = (n + int(mask.sum()), f + int(found[0][mask].sum()), u + int(unseen[0][mask].sum()))
            for variant, paint in zip(variants, (None, unseen & ~found, unseen)):
                rgb = out.rgb[0].double()
                if paint is not None:
                    rgb = torch.lerp(rgb, fill[:3].double().expand_as(rgb), paint[0, :, None].double() * float(fill[3]))
                per_view[variant]["all"].append(psnr(rgb, target))
                for name in regions_of_interest[1:]:
                    mask = torch.from_numpy(regions[name].reshape(-1))
                    if mask.sum() >= 20:
                        per_view[variant][name].append(psnr(rgb[mask], target[mask]))
    for variant in variants:
        for name, values in per_view[variant].items():
            if values:
                scores[variant][name].append(float(np.mean(values)))
    print(ids[index], " | ".join(f"{np.mean(per_view[v]['all']):.3f}" for v in variants), flush=True)
for name, (n, f, u) in counts.items():
    print(f"{name} pixels {n}: the surface search finds a surface on {f / max(n, 1):.3f}, no source sees the rendered surface on {u / max(n, 1):.3f}")
print(f"mean over scenes {start}-{stop - 1} (per image, then per scene; a region's mean over the views with 20 px of it):")
for variant in variants:
    print(f"{variant}: " + ", ".join(f"{name} {np.mean(v):.3f}" for name, v in scores[variant].items() if v))
