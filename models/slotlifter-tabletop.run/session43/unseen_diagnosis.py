"""Session 43 diagnosis: on the novel views' table no source sees (and on the backdrop), which rule of the shipped
file's `_with_measured_colour` painted each pixel - the measured surface found (`found`), the backdrop past the measured
box (`past`), or neither (the decoder, with `decoder.unseen_fill`) - and the PSNR of each group, against what the
probe's two colours would give there (the backdrop's; the background slot's, which the unseen fill paints) and the
ceiling's estimate (tools/psnr_ceiling.py: the mean colour of the seen pixels there).
python THIS CKPT START STOP (val scene indices; one 64x64 view per render chunk, so one record per view)."""
import sys
from collections import defaultdict
from pathlib import Path
import numpy as np
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer, view_ceiling
import slotlifter_node.model.slotlifter as slotlifter
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir

records = defaultdict(list)
_distance, _beyond, _probe = slotlifter.measured_surface_distance, slotlifter.beyond_measured, slotlifter.SlotLifter._probe_colours


def distance(*args, **kwargs):
    out = _distance(*args, **kwargs)
    records["found"].append(out[1][0].numpy())
    return out


def beyond(*args, **kwargs):
    out = _beyond(*args, **kwargs)
    records["outside"].append(out[0].numpy())
    return out


def probe(self, *args, **kwargs):
    out = _probe(self, *args, **kwargs)
    records["probe"].append(out[0].numpy())
    return out


slotlifter.measured_surface_distance, slotlifter.beyond_measured, slotlifter.SlotLifter._probe_colours = distance, beyond, probe
data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
ids = read_dataset_index(data).splits["val"]
sq, n = defaultdict(float), defaultdict(int)  # (region, group, colour) -> summed squared error, pixel count


def add(region, group, colour, error):
    sq[region, group, colour] += float(error.sum())
    n[region, group, colour] += error.shape[0]


for index in range(int(sys.argv[2]), int(sys.argv[3])):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    records.clear()
    rendered = renderer.novel_views(index, meta)
    views = {c.name: (c, read_view(scene_dir(data, ids[index]), c)) for c in meta.cameras}
    sources = [views[c.name] for c in meta.source_cameras]
    for k, name in enumerate(rendered):
        camera, view = views[name]
        ceiling = view_ceiling(sources, camera, view, 0.02)
        target = view.rgb.reshape(-1, 3) / 255.0
        found, outside, probe_rgba = records["found"][k], records["outside"][k], records["probe"][k]
        groups = {"found": found, "past": ~found & outside, "neither": ~found & ~outside}
        colours = {"model": rendered[name][0].reshape(-1, 3), "backdrop probe": np.broadcast_to(probe_rgba[:3], target.shape),
                   "table probe": np.broadcast_to(probe_rgba[4:7], target.shape), "ceiling": ceiling.estimate.reshape(-1, 3)}
        for region in ("unseen_table", "backdrop"):
            mask = ceiling.regions[region].reshape(-1)
            for group, member in groups.items():
                pick = mask & member
                for colour, image in colours.items():
                    add(region, group, colour, ((image[pick] - target[pick]) ** 2).sum(-1))
    print(ids[index], "done", flush=True)
for (region, group, colour), error in sorted(sq.items()):
    if n[region, group, colour]:
        mse = error / (3 * n[region, group, colour])
        print(f"{region:13s} {group:8s} {colour:15s} pixels {n[region, group, colour]:6d}  PSNR {-10 * np.log10(max(mse, 1e-12)):6.2f}")
