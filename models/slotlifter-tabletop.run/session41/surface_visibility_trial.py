"""Session 41 trial: novel-view PSNR (all, and by region) of the shipped file with other tests of which source
views may lend their colour to the point the surface search found (`decoder.surface_colour`): the shipped
`decoder.occlusion_margin` (0.3: a view that measured a surface that much nearer is hidden), tighter margins, and
"agree": only the views whose measured depth there lies within a tolerance of the point's z-depth.
Every other point (the volume rendering) keeps the shipped test.
python THIS CKPT START STOP (val scene indices)."""
import sys
from pathlib import Path
import dataclasses
import numpy as np
import torch
sys.path.insert(0, "tools")
import slotlifter_node.model.slotlifter as sl
from psnr_ceiling import ModelRenderer, view_ceiling
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.model.measured_depth import measured_mismatch, measured_occlusion
from slotlifter_node.training.metrics import psnr

variant = {"test": None}  # None: the shipped test; ("margin", m) or ("agree", t) at the found surface
original_decode = sl.SlotLifter._decode
original_visibility = sl.SlotLifter._measured_visibility
at_surface = {"on": False}


def decode(self, *args, **kwargs):
    at_surface["on"] = kwargs.get("only_sample") is not None
    try:
        return original_decode(self, *args, **kwargs)
    finally:
        at_surface["on"] = False


def visibility(self, samples, points, source):
    if not at_surface["on"] or variant["test"] is None:
        return original_visibility(self, samples, points, source)
    kind, value = variant["test"]
    if kind == "margin":
        hidden = measured_occlusion(points, source, value)
    else:
        hidden = ~(measured_mismatch(points, source)[1] < value)
    return dataclasses.replace(samples, visible=samples.visible & ~hidden)


sl.SlotLifter._decode = decode
sl.SlotLifter._measured_visibility = visibility

data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
assert renderer.model.config.decoder.surface_colour, "give a file with decoder.surface_colour on"
assert renderer.model.config.decoder.surface_source_mean is None, "give a file without decoder.surface_source_mean (session 40's)"
start, stop = int(sys.argv[2]), int(sys.argv[3])
ids = read_dataset_index(data).splits["val"]
tests = [None, ("margin", 0.1), ("margin", 0.05), ("margin", 0.03), ("agree", 0.03), ("agree", 0.015)]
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
        for view in (v for v in scene.views if v.role == "novel"):
            rays = view.target.rays(renderer.dataset.near, renderer.dataset.far)
            truth = read_view(scene_dir(data, ids[index]), cameras[view.name])
            target = torch.from_numpy(truth.rgb.reshape(-1, 3).astype(np.float64) / 255.0)
            regions = view_ceiling(sources, cameras[view.name], truth, 0.02).regions
            for test in tests:
                variant["test"] = test
                rgb = renderer.model.render_rays(encoding, rays, chunk_size=4096).rgb[0].double().clamp(0, 1)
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
