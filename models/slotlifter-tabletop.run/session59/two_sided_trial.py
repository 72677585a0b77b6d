"""Session 59 trial: the depth-mesh crossing counted either way (a ray passing from behind a view's patch to in front of
it too, as open3d's ray-triangle hits count a triangle from either side), on the shipped file (mesh_span 0.03): the
code's `mesh_crossing` with its direction test replaced. Per-scene lines for session55/paired_psnr.py.
python THIS CKPT START STOP"""
import sys
from pathlib import Path
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means
import slotlifter_node.model.slotlifter as slotlifter
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir
from slotlifter_node.model.measured_depth import _patch_offset


def two_sided_crossing(origins, directions, distances, source, span):
    points = origins[:, :, None] + directions[:, :, None] * distances[..., None]
    behind, on_patch, surface = (x.unflatten(-1, distances.shape[1:]) for x in _patch_offset(points.flatten(1, 2), source, span))
    joined = (surface[..., 1:] - surface[..., :-1]).abs() <= span * torch.minimum(surface[..., 1:], surface[..., :-1])
    before, after = behind[..., :-1], behind[..., 1:]
    crosses = on_patch[..., :-1] & on_patch[..., 1:] & joined & ((before <= 0) != (after <= 0))
    fraction = (before / (before - after).where((before - after).abs() > 1e-12, torch.ones_like(before))).clamp(0.0, 1.0)
    at = distances[:, None, :, :-1] + fraction * (distances[:, None, :, 1:] - distances[:, None, :, :-1])
    nearest = at.masked_fill(~crosses, float("inf")).amin(dim=-1).amin(dim=1)
    crossed = nearest.isfinite()
    return torch.where(crossed, nearest, torch.zeros_like(nearest)), crossed


slotlifter.mesh_crossing = two_sided_crossing
data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
ids = read_dataset_index(data).splits["val"]
name = "two-sided"
scores = {name: {c: [] for c in TRIAL_COLUMNS}}
for index in range(int(sys.argv[2]), int(sys.argv[3])):
    add_trial_row(scores[name], data, ids[index], read_scene_meta(scene_dir(data, ids[index])), renderer, index)
    print(f"{ids[index]} {name}:{scores[name]['model_psnr'][-1]:.3f}", flush=True)
print_trial_means(scores, int(sys.argv[2]), int(sys.argv[3]))
