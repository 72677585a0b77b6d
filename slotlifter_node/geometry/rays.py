"""Batched torch camera maths for the model, training and perception: the twin of `geometry.camera`.

Same convention as `Camera` (OpenCV: x right, y down, z forward; `cam_to_world` 4x4; intrinsics
in pixels; pixel centres at +0.5). No lens distortion here: images are undistorted before they
reach the model. Leading dimensions broadcast, so one function serves [B, V, ...] and [...].
"""

from __future__ import annotations

import torch
from torch import Tensor

# z below this (model units) counts as "not in front of the camera"; it also keeps the
# perspective division finite for points on the camera plane.
MIN_DEPTH = 1e-6


def pixel_centres(height: int, width: int, device: torch.device | str | None = None, dtype: torch.dtype = torch.float32) -> Tensor:
    """[H*W, 2] pixel-centre coordinates (u, v) = (col + 0.5, row + 0.5), row-major."""
    rows, cols = torch.meshgrid(
        torch.arange(height, device=device, dtype=dtype) + 0.5,
        torch.arange(width, device=device, dtype=dtype) + 0.5,
        indexing="ij",
    )
    return torch.stack([cols, rows], dim=-1).reshape(-1, 2)


def pixel_rays(intrinsics: Tensor, cam_to_world: Tensor, pixels: Tensor) -> tuple[Tensor, Tensor]:
    """Rays through continuous pixel positions.

    intrinsics: [..., 3, 3]; cam_to_world: [..., 4, 4]; pixels: [..., N, 2] (u, v).
    Returns origins [..., N, 3] (the camera centre) and unit directions [..., N, 3], world frame.
    """
    homogeneous = torch.cat([pixels, torch.ones_like(pixels[..., :1])], dim=-1)
    directions_cam = homogeneous @ torch.linalg.inv(intrinsics).transpose(-1, -2)
    directions = directions_cam @ cam_to_world[..., :3, :3].transpose(-1, -2)
    directions = directions / directions.norm(dim=-1, keepdim=True)
    origins = cam_to_world[..., None, :3, 3].expand_as(directions)
    return origins, directions


def camera_grid_rays(intrinsics: Tensor, cam_to_world: Tensor, height: int, width: int) -> tuple[Tensor, Tensor]:
    """Rays through every pixel centre of H x W images: origins, directions [..., H*W, 3], row-major."""
    pixels = pixel_centres(height, width, device=intrinsics.device, dtype=intrinsics.dtype)
    return pixel_rays(intrinsics, cam_to_world, pixels)


def depth_points(origins: Tensor, directions: Tensor, cam_to_world: Tensor, z: Tensor) -> Tensor:
    """Surface points of rays from `pixel_rays` whose z-depth along the optical axis is known.

    origins, directions: [..., N, 3]; cam_to_world: [..., 4, 4]; z: [..., N]. Returns [..., N, 3]
    (NaN where z is NaN).
    """
    along_axis = (directions * cam_to_world[..., None, :3, 2]).sum(dim=-1)  # cos to the optical axis
    return origins + directions * (z / along_axis)[..., None]


def project_points(points: Tensor, intrinsics: Tensor, cam_to_world: Tensor) -> tuple[Tensor, Tensor]:
    """World points into every camera of their scene.

    points: [B, N, 3]; intrinsics: [B, V, 3, 3]; cam_to_world: [B, V, 4, 4].
    Returns uv [B, V, N, 2] in pixels and z [B, V, N], the depth along each optical axis
    (negative behind the camera, where uv is meaningless).
    """
    rotation = cam_to_world[..., :3, :3]  # [B, V, 3, 3]
    centre = cam_to_world[..., None, :3, 3]  # [B, V, 1, 3]
    # world -> camera for row vectors: (p - c) R, the transpose of R^T (p - c)
    points_cam = (points[:, None] - centre) @ rotation  # [B, V, N, 3]
    z = points_cam[..., 2]
    safe_z = torch.where(z.abs() < MIN_DEPTH, torch.full_like(z, MIN_DEPTH), z)
    normalised = points_cam[..., :2] / safe_z[..., None]
    uv = normalised @ intrinsics[..., :2, :2].transpose(-1, -2) + intrinsics[..., None, :2, 2]
    return uv, z


def in_image(uv: Tensor, z: Tensor, height: int, width: int) -> Tensor:
    """[..., N] bool: in front of the camera and inside the H x W image (pixel edges inclusive)."""
    u, v = uv[..., 0], uv[..., 1]
    return (z > MIN_DEPTH) & (u >= 0) & (u <= width) & (v >= 0) & (v <= height)
