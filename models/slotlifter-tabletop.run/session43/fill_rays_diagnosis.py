"""Session 43 diagnosis: the rays `decoder.unseen_surface_fill` paints (no measured surface found, not painted as the
backdrop, the rendered surface seen by no source view), split by what the ground truth has there (tools/psnr_ceiling.py's
regions); per region the pixel count, the PSNR with and without the fill's colour, and the rendered opacity and
depth / far quartiles - what could tell the backdrop's rays from the table's.
python THIS CKPT START STOP (val scene indices; CKPT with unseen_surface_fill on, as session43/ship.yaml; each view
rendered with the fill and without)."""
import dataclasses
import sys
from collections import defaultdict
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import view_ceiling
import slotlifter_node.model.slotlifter as slotlifter
from slotlifter_node.data.datasets import SceneRayDataset, open_scenes
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.training.checkpoint import load_checkpoint
from slotlifter_node.training.evaluate import render_view

_with = slotlifter.SlotLifter._with_measured_colour
plain = {}


def with_measured(self, decoder, encoding, rays, t, rendered, *args):
    if rendered.rgb is not None:  # not the probe's render, which has no colour
        plain["opacity"], plain["depth"], plain["far"] = rendered.opacity, rendered.depth, rays.far
    return _with(self, decoder, encoding, rays, t, rendered, *args)


slotlifter.SlotLifter._with_measured_colour = with_measured
data = Path("data/tabletop-64")
model, preset, _ = load_checkpoint(Path(sys.argv[1]), map_location="cpu")
model.eval()
filling = model.config
without = dataclasses.replace(filling, decoder=dataclasses.replace(filling.decoder, unseen_surface_fill=False))
dataset = SceneRayDataset(open_scenes(data, "val", num_source_views=preset.data.num_source_views), preset.data, ray_batch=1)
ids = read_dataset_index(data).splits["val"]
stats = defaultdict(lambda: defaultdict(list))
for index in range(int(sys.argv[2]), int(sys.argv[3])):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    scene = dataset.full_scene(index)
    with torch.no_grad():
        encoding = model.encode_scene(scene.source.batched())
    views = {c.name: (c, read_view(scene_dir(data, ids[index]), c)) for c in meta.cameras}
    sources = [views[c.name] for c in meta.source_cameras]
    for view in (v for v in scene.views if v.role == "novel"):
        with torch.no_grad():
            model.config = without
            before = render_view(model, encoding, view, dataset.near, dataset.far, 4096).rgb.reshape(-1, 3)
            model.config = filling
            after = render_view(model, encoding, view, dataset.near, dataset.far, 4096).rgb.reshape(-1, 3)
        camera, truth = views[view.name]
        ceiling = view_ceiling(sources, camera, truth, 0.02)
        target = truth.rgb.reshape(-1, 3) / 255.0
        filled = ~np.isclose(before, after).all(axis=-1)  # the rays the fill changed
        for region, mask in ceiling.regions.items():
            pick = mask.reshape(-1) & filled
            s = stats[region]
            s["n"].append(int(pick.sum()))
            s["before"].append(((before[pick] - target[pick]) ** 2).sum())
            s["after"].append(((after[pick] - target[pick]) ** 2).sum())
            s["opacity"].extend(plain["opacity"][0].numpy()[pick].tolist())
            s["depth_over_far"].extend((plain["depth"][0] / plain["far"][0]).numpy()[pick].tolist())
    print(ids[index], "done", flush=True)
for region, s in stats.items():
    n = sum(s["n"])
    if not n:
        print(f"{region:13s} pixels 0")
        continue
    psnr = lambda e: -10 * np.log10(max(sum(e) / (3 * n), 1e-12))
    q = lambda v: " / ".join(f"{x:.2f}" for x in np.quantile(v, [0.25, 0.5, 0.75]))
    print(f"{region:13s} pixels {n:6d}  PSNR without the fill {psnr(s['before']):6.2f}, with {psnr(s['after']):6.2f};"
          f" opacity quartiles {q(s['opacity'])}; depth/far quartiles {q(s['depth_over_far'])}")
