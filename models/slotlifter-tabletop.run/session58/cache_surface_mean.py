"""Session 58: cache, per novel view of val scenes, what the colour's mix with the source pixels at the found surface
reads (the rendered rgb, found, the per-view colours / agreement / cosines there, the background slot's probability), so
that variants of decoder.surface_source_mean and surface_source_view_weighting are scored without rendering again.
python THIS CKPT START STOP OUT.pt"""
import sys
from pathlib import Path
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer
import slotlifter_node.model.slotlifter as sl
from slotlifter_node.model.measured_depth import on_measured_surface
from slotlifter_node.model.lifting import view_cosines
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir
from slotlifter_node.training.evaluate import render_view

checkpoint, start, stop, out = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), Path(sys.argv[4])
data = Path("data/tabletop-64")
renderer = ModelRenderer(checkpoint, data, "val")
model = renderer.model
calls = {"found": [], "colours": [], "seen": [], "cosine": []}
original_surface, original_mean = sl.SlotLifter._measured_surface, sl.mean_source_colour


def measured_surface(self, rays, rendered, source):
    distance, found = original_surface(self, rays, rendered, source)
    calls["found"].append(found[0])
    return distance, found


def mean_colour(points, source, tolerance, depth_edge=None, directions=None, view_weighting=0.0):
    (colours,), seen = on_measured_surface(points, source, tolerance, [source.images], depth_edge)
    calls["colours"].append(colours[0].half()); calls["seen"].append(seen[0]); calls["cosine"].append(view_cosines(points, directions, source)[0].half())
    return original_mean(points, source, tolerance, depth_edge, directions, view_weighting)


sl.SlotLifter._measured_surface, sl.mean_source_colour = measured_surface, mean_colour
ids = read_dataset_index(data).splits["val"]
cache = []
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    scene = renderer.dataset.full_scene(index)
    with torch.no_grad():
        encoding = model.encode_scene(scene.source.batched())
        for view in (v for v in scene.views if v.role == "novel"):
            for value in calls.values():
                value.clear()
            prediction = render_view(model, encoding, view, renderer.dataset.near, renderer.dataset.far, 4096)
            cache.append({"scene": ids[index], "index": index, "view": view.name, "rgb": torch.from_numpy(prediction.rgb),
                          "background": prediction.slot_probs[0], "found": torch.cat(calls["found"]),
                          "colours": torch.cat(calls["colours"], dim=1), "seen": torch.cat(calls["seen"], dim=1),
                          "cosine": torch.cat(calls["cosine"], dim=1)})
    print(ids[index], flush=True)
    torch.save(cache, out)
