"""Session 40 trial: the measured-surface search with depth read edge-aware. Bilinear depth across a silhouette
(object beside table) makes a phantom surface between the two that no camera saw; where the 2x2 pixels around a
projection differ by more than JUMP (model units) a point must instead lie on one of those pixels' own depths.
python THIS JUMP [tools/psnr_ceiling.py arguments]   (JUMP 0: the shipped search, for a baseline)"""
import sys
import torch
import torch.nn.functional as F
sys.path.insert(0, "tools")
import psnr_ceiling
import slotlifter_node.model.measured_depth as md
from slotlifter_node.geometry.rays import in_image, project_points

JUMP = float(sys.argv.pop(1))
shipped = md.measured_mismatch


def corner_depths(points, source):
    """[B, V, N, 4]: the measured depth of the 4 pixels whose centres surround each projection (NaN outside)."""
    height, width = source.image_size
    uv, _ = project_points(points, source.intrinsics, source.cam_to_world)
    depth = source.depth.to(points.dtype).flatten(0, 1)[:, None]  # [B*V, 1, H, W]
    corners = []
    for du in (-0.5, 0.5):
        for dv in (-0.5, 0.5):
            shifted = uv + torch.tensor([du, dv], dtype=uv.dtype)
            grid = (shifted * torch.tensor([2.0 / width, 2.0 / height], dtype=uv.dtype) - 1.0).flatten(0, 1)[:, :, None, :]
            value = F.grid_sample(depth, grid, mode="nearest", padding_mode="border", align_corners=False)[:, 0, :, 0]
            corners.append(value.unflatten(0, uv.shape[:2]))
    return torch.stack(corners, dim=-1)


def edge_aware_mismatch(points, source, maps=()):
    sampled, mismatch = shipped(points, source, maps)
    if maps:  # the masks' use: unchanged
        return sampled, mismatch
    _, z = project_points(points, source.intrinsics, source.cam_to_world)
    corners = corner_depths(points, source)
    jump = (corners.amax(dim=-1) - corners.amin(dim=-1)) > JUMP  # NaN corners: False, and bilinear gives inf there anyway
    to_corner = (z[..., None] - corners).abs().nan_to_num(nan=float("inf")).amin(dim=-1)
    return sampled, torch.where(jump & mismatch.isfinite(), to_corner, mismatch)


if JUMP > 0:
    md.measured_mismatch = edge_aware_mismatch
psnr_ceiling.main()
