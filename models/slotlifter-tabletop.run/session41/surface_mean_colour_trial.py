"""Session 41 trial: novel-view PSNR (all, and by region) of the shipped file when the rays whose measured surface
the search found (`decoder.surface_colour`'s rays) take the plain mean of the source pixels that see that point
(in the image, their measured depth within a tolerance of its z-depth: what tools/psnr_ceiling.py does at the true
surface) in place of a share of the decoder's blended colour (share 1: the mean alone); with `foreground`, one share
on the foreground and another on the rest, by the rendered probability that the ray's surface belongs to an object
slot (opacity * (1 - the background slot's)). Rays no view agrees on keep the decoder's colour. From one render per
view (the rule recolours after rendering).
python THIS CKPT START STOP [confirm | foreground | spread] (val scene indices; confirm: the share picked on 40-59
and its neighbours; spread: the mean alone where two or more source pixels agree and their colours lie within a
gate of each other, channel by channel, max minus min). The outputs committed beside it were written when the variants were labelled (share, tolerance), the same
share on every ray, and the foreground variants came from a copy of this script; a label reads (share on the
foreground, share on the rest, tolerance) now."""
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer, view_ceiling
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.model.measured_depth import SurfaceSearch, measured_mismatch, measured_surface_distance
from slotlifter_node.training.metrics import psnr

data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
assert renderer.model.config.decoder.surface_colour, "give a file with decoder.surface_colour on"
assert renderer.model.config.decoder.surface_source_mean is None, "give a file without decoder.surface_source_mean (session 40's)"
start, stop = int(sys.argv[2]), int(sys.argv[3])
ids = read_dataset_index(data).splits["val"]
# (share of the mean on the foreground, on the rest, tolerance in model units of z-depth: 0.067 is the ceiling's 2 %
# at about 1 m)
mode = sys.argv[4] if len(sys.argv) > 4 else None
tests = [None] + [(share, share, t) for t in (0.03, 0.067) for share in (0.3, 0.5, 0.7)] + [(1.0, 1.0, 0.067)]
if mode == "confirm":
    tests = [None] + [(share, share, 0.067) for share in (0.2, 0.3, 0.4)]
elif mode == "foreground":
    tests = [None] + [(fg, bg, 0.067) for fg, bg in ((0.3, 0.3), (0.5, 0.0), (0.5, 0.15), (0.5, 0.3), (0.7, 0.0), (0.7, 0.15), (0.7, 0.3))]
elif mode == "spread":  # a fourth element: the gate
    tests = [None, (0.3, 0.3, 0.067)] + [(0.3, 0.3, 0.067, gate) for gate in (0.03, 0.06, 0.1, 0.2)] + [(0.0, 0.0, 0.067, 0.06)]
regions_of_interest = ("all", "object", "seen_table", "unseen_table", "backdrop")
scene_scores = {t: {r: [] for r in regions_of_interest} for t in tests}
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    cameras = {c.name: c for c in meta.cameras}
    sources = [(c, read_view(scene_dir(data, ids[index]), c)) for c in meta.source_cameras]
    scene = renderer.dataset.full_scene(index)
    per_view = {t: {r: [] for r in regions_of_interest} for t in tests}
    with torch.no_grad():
        encoding = renderer.model.encode_scene(scene.source.batched())
        source = encoding.source
        for view in (v for v in scene.views if v.role == "novel"):
            rays = view.target.rays(renderer.dataset.near, renderer.dataset.far)
            out = renderer.model.render_rays(encoding, rays, chunk_size=4096)
            distance, found = measured_surface_distance(rays.origins, rays.directions, out.depth, source, SurfaceSearch(), best_match=True)
            points = rays.origins + rays.directions * distance[..., None]  # [1, R, 3]
            (colours,), mismatch = measured_mismatch(points, source, [source.images])  # [1, V, R, 3], [1, V, R]
            truth = read_view(scene_dir(data, ids[index]), cameras[view.name])
            target = torch.from_numpy(truth.rgb.reshape(-1, 3).astype(np.float64) / 255.0)
            regions = view_ceiling(sources, cameras[view.name], truth, 0.02).regions
            model_rgb = out.rgb[0].double().clamp(0, 1)
            for test in tests:
                rgb = model_rgb
                if test is not None:
                    agree = (mismatch < test[2])[0].double()  # [V, R]
                    count = agree.sum(dim=0)
                    mean = (colours[0].double() * agree[..., None]).sum(dim=0) / count.clamp_min(1)[:, None]
                    foreground = (out.opacity[0] * (1 - out.slot_probs[0, :, 0])).double()  # [R]
                    share = test[0] * foreground + test[1] * (1 - foreground)
                    if len(test) > 3:
                        seen = agree[..., None] > 0
                        spread = (colours[0].double().masked_fill(~seen, -1).amax(dim=0) - colours[0].double().masked_fill(~seen, 2).amin(dim=0)).amax(dim=-1)
                        share = torch.where((count >= 2) & (spread < test[3]), 1.0, share)
                    mean = torch.lerp(model_rgb, mean, share[:, None])
                    rgb = torch.where((found[0] & (count > 0))[:, None], mean, model_rgb)
                per_view[test]["all"].append(psnr(rgb, target))
                for name in regions_of_interest[1:]:
                    mask = torch.from_numpy(regions[name].reshape(-1))
                    if mask.sum() >= 20:
                        per_view[test][name].append(psnr(rgb[mask], target[mask]))
    for test in tests:
        for name, values in per_view[test].items():
            if values:
                scene_scores[test][name].append(float(np.mean(values)))
    print(ids[index], " ".join(f"{test}:{np.mean(per_view[test]['all']):.3f}" for test in tests), flush=True)
print(f"mean over scenes {start}-{stop - 1} (per image, then per scene; a region's mean over the views that have 20 px of it):")
base = np.array(scene_scores[None]["all"])
for test in tests:
    diff = np.array(scene_scores[test]["all"]) - base
    print(f"{test}: " + ", ".join(f"{name} {np.mean(v):.3f}" for name, v in scene_scores[test].items())
          + f"; all minus shipped {diff.mean():+.3f} (se {diff.std(ddof=1) / np.sqrt(len(diff)) if len(diff) > 1 else 0:.3f}, {int((diff > 0).sum())} of {len(diff)} higher)")
