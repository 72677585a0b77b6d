"""Session 60 trial: each object's depth mesh stops at its pixel centres, half a pixel inside its silhouette, so a
novel ray at its rim crosses no patch of it and finds the table behind. Here a quad the span breaks (a silhouette) is
read as its nearest corner's depth - each pixel's own footprint, out to half way to its neighbours - instead of no
surface; `mesh_crossing`'s joined test already refuses the step between two footprints as a crossing. The code's
`_patch_offset` replaced, all else as shipped (mesh_span 0.03, crossings counted either way). Per-scene lines for
session55/paired_psnr.py.  python THIS CKPT START STOP [front]
(front: only a broken quad's corners within the span of its nearest keep their footprint)."""
import sys
from pathlib import Path
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means
import slotlifter_node.model.measured_depth as measured_depth
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir
from slotlifter_node.geometry.rays import project_points

assert "!= (after <= 0)" in open(measured_depth.__file__).read(), "needs the two-sided crossing (session 60)"


def footprint_offset(points, source, span):
    depth = measured_depth._measured_depth(source).to(points.dtype)
    height, width = source.image_size
    uv, z = project_points(points, source.intrinsics, source.cam_to_world)
    x, y = uv[..., 0] - 0.5, uv[..., 1] - 0.5
    col, row = x.floor(), y.floor()
    inside = (z > 0) & (col >= 0) & (col <= width - 2) & (row >= 0) & (row <= height - 2) & source.view_mask[..., None]
    col, row = col.clamp(0, width - 2).long(), row.clamp(0, height - 2).long()
    flat = depth.flatten(2)
    corner = torch.stack([flat.gather(-1, (row + dr) * width + col + dc) for dr in (0, 1) for dc in (0, 1)])
    low, high = corner.aminmax(dim=0)
    smooth = low.isfinite() & high.isfinite() & (high <= (1.0 + span) * low)
    fx, fy = x - col, y - row
    bilinear = (corner[0] * (1 - fx) + corner[1] * fx) * (1 - fy) + (corner[2] * (1 - fx) + corner[3] * fx) * fy
    nearest = corner.gather(0, ((fy >= 0.5).long() * 2 + (fx >= 0.5).long())[None])[0]
    if FRONT_ONLY:  # only the nearer side of a silhouette keeps its footprint: the object's rim, not the table's
        nearest = nearest.masked_fill(nearest > (1.0 + span) * low, float("nan"))
    surface = torch.where(smooth, bilinear, nearest)
    on_patch = inside & surface.isfinite()
    surface = surface.masked_fill(~on_patch, 0.0)
    return z - surface, on_patch, surface


FRONT_ONLY = len(sys.argv) > 4 and sys.argv[4] == "front"
measured_depth._patch_offset = footprint_offset
data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
ids = read_dataset_index(data).splits["val"]
name = "footprint-front" if FRONT_ONLY else "footprint"
scores = {name: {c: [] for c in TRIAL_COLUMNS}}
for index in range(int(sys.argv[2]), int(sys.argv[3])):
    add_trial_row(scores[name], data, ids[index], read_scene_meta(scene_dir(data, ids[index])), renderer, index)
    print(f"{ids[index]} {name}:{scores[name]['model_psnr'][-1]:.3f}", flush=True)
print_trial_means(scores, int(sys.argv[2]), int(sys.argv[3]))
