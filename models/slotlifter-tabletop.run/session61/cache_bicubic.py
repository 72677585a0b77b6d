"""Session 61: session58/cache_surface_mean.py's cache (what the colour's mix with the source pixels reads, per novel
view of val scenes) with the source colours read bicubically too ("bicubic"; the nearest pixel where the view's depth
spans a silhouette, as `measured_depth.measured_mismatch` reads the bilinear ones), so that `score_interp.py` scores the
mix with either read without rendering again. python THIS CKPT START STOP OUT.pt"""
import sys
from pathlib import Path
import torch
import torch.nn.functional as F
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer
import slotlifter_node.model.slotlifter as sl
from slotlifter_node.model.measured_depth import on_measured_surface, _depth_span
from slotlifter_node.model.lifting import view_cosines
from slotlifter_node.geometry.rays import project_points
from slotlifter_node.data.format import read_dataset_index
from slotlifter_node.training.evaluate import render_view

checkpoint, start, stop, out = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), Path(sys.argv[4])
data = Path("data/tabletop-64")
renderer = ModelRenderer(checkpoint, data, "val")
model = renderer.model
calls = {"found": [], "colours": [], "bicubic": [], "seen": [], "cosine": []}
original_surface, original_mean = sl.SlotLifter._measured_surface, sl.mean_source_colour


def measured_surface(self, rays, rendered, source):
    distance, found = original_surface(self, rays, rendered, source)
    calls["found"].append(found[0])
    return distance, found


def bicubic_colours(points, source, nearest, depth_edge):
    """points [1, N, 3] -> [V, N, 3] the source images read bicubically, `nearest` [V, N, 3] where the depth spans an edge."""
    height, width = source.image_size
    uv, _ = project_points(points, source.intrinsics, source.cam_to_world)
    grid = (uv * torch.tensor([2.0 / width, 2.0 / height]) - 1.0).flatten(0, 1)[:, :, None, :]
    images = source.images.flatten(0, 1).to(grid.dtype)
    read = F.grid_sample(images, grid, mode="bicubic", padding_mode="border", align_corners=False)[..., 0].transpose(1, 2)
    span = F.grid_sample(_depth_span(source.depth).flatten(0, 1), grid, mode="nearest", align_corners=False)[..., 0].transpose(1, 2)
    return torch.where(span > depth_edge, nearest, read.clamp(0, 1))


def mean_colour(points, source, tolerance, depth_edge=None, directions=None, view_weighting=0.0):
    (colours,), seen = on_measured_surface(points, source, tolerance, [source.images], depth_edge)
    calls["colours"].append(colours[0].half()); calls["seen"].append(seen[0])
    calls["bicubic"].append(bicubic_colours(points, source, colours[0], depth_edge).half())
    calls["cosine"].append(view_cosines(points, directions, source)[0].half())
    return original_mean(points, source, tolerance, depth_edge, directions, view_weighting)


sl.SlotLifter._measured_surface, sl.mean_source_colour = measured_surface, mean_colour
ids = read_dataset_index(data).splits["val"]
cache = []
for index in range(start, stop):
    scene = renderer.dataset.full_scene(index)
    with torch.no_grad():
        encoding = model.encode_scene(scene.source.batched())
        for view in (v for v in scene.views if v.role == "novel"):
            for value in calls.values():
                value.clear()
            prediction = render_view(model, encoding, view, renderer.dataset.near, renderer.dataset.far, 4096)
            cache.append({"scene": ids[index], "index": index, "view": view.name, "rgb": torch.from_numpy(prediction.rgb),
                          "background": prediction.slot_probs[0], "found": torch.cat(calls["found"]),
                          **{k: torch.cat(calls[k], dim=1) for k in ("colours", "bicubic", "seen", "cosine")}})
    print(ids[index], flush=True)
    torch.save(cache, out)
