"""Slot-guided feature lifting: 3D sample points read the source views they project into (spec section 2)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from slotlifter_node.geometry.rays import in_image, project_points
from slotlifter_node.model.attention import xavier_linear
from slotlifter_node.model.config import LiftingConfig
from slotlifter_node.types import SourceViews


@dataclass(frozen=True, eq=False)
class ViewSamples:
    """What every source view shows at the projections of N points.

    values: [B, V, N, 3 + D_f] bilinear RGB, then features.
    visible: [B, V, N] bool: in front of the camera, inside the image, view not padded.
    cosine: [B, V, N] cosine between each point's target ray and the ray from view v's centre to
        the point (1 = the source camera looks along the target ray), for colour blending; None
        when not asked for.
    """

    values: Tensor
    visible: Tensor
    cosine: Tensor | None = None


def sample_views(
    points: Tensor, source: SourceViews, features: Tensor, detail: Tensor | None = None, *, directions: Tensor | None = None
) -> ViewSamples:
    """points [B, N, 3]; features [B, V, D_f, h, w]; detail [B, V, D_f, h', w'] (any resolution)
    or None, added to the features; directions [B, N, 3]: the unit target-ray direction at each
    point, for the views' cosines (None = no cosines)."""
    maps = [source.images, features.to(source.images.dtype)]
    if detail is not None:
        maps.append(detail.to(source.images.dtype))
    (rgb, feats, *detail_values), visible, _ = sample_maps(points, source, maps)
    if detail_values:
        feats = feats + detail_values[0]
    cosine = None if directions is None else view_cosines(points, directions, source)
    return ViewSamples(torch.cat([rgb, feats], dim=-1), visible, cosine)


def view_cosines(points: Tensor, directions: Tensor, source: SourceViews) -> Tensor:
    """points, directions [B, N, 3] (unit) -> [B, V, N] the cosine between each direction and the ray from view v's
    centre to the point (1 = the source camera looks along it)."""
    from_view = F.normalize(points[:, None] - source.cam_to_world[:, :, None, :3, 3], dim=-1)  # [B, V, N, 3]
    return (from_view * directions[:, None]).sum(dim=-1)


def sample_maps(points: Tensor, source: SourceViews, maps: list[Tensor], nearest_maps: list[Tensor] = ()) -> tuple[list[Tensor], Tensor, Tensor]:
    """Per-view maps [B, V, C, h, w] (each at any resolution), bilinearly sampled at the projections of
    points [B, N, 3], and `nearest_maps` read from the nearest pixel there, projecting only once: values
    [B, V, N, C] per map (maps, then nearest_maps), visibility [B, V, N] as in `sample_views`, and the
    points' z-depth [B, V, N] in each view."""
    height, width = source.image_size
    uv, z = project_points(points, source.intrinsics, source.cam_to_world)  # [B, V, N, 2], [B, V, N]
    visible = in_image(uv, z, height, width) & source.view_mask[..., None]
    # grid_sample's align_corners=False puts -1 / +1 at the outer pixel EDGES, so a pixel centre
    # u = col + 0.5 maps to 2u/W - 1: the +0.5 convention of our cameras, for any map resolution.
    scale = torch.tensor([2.0 / width, 2.0 / height], device=uv.device, dtype=uv.dtype)
    grid = (uv * scale - 1.0).flatten(0, 1)[:, :, None, :]  # [B*V, N, 1, 2]
    modes = [("bilinear", m) for m in maps] + [("nearest", m) for m in nearest_maps]
    values = [_grid_sample(m.flatten(0, 1).to(grid.dtype), grid, mode).unflatten(0, (source.batch_size, source.num_views)) for mode, m in modes]
    return values, visible, z


def _grid_sample(maps: Tensor, grid: Tensor, mode: str) -> Tensor:
    """maps [M, C, H, W], grid [M, N, 1, 2] -> [M, N, C]."""
    sampled = F.grid_sample(maps, grid, mode=mode, padding_mode="zeros", align_corners=False)
    return sampled[..., 0].transpose(1, 2)


class FeatureLifting(nn.Module):
    """What the source views show at N points (`ViewSamples`) -> lifted features [B, N, D]; zero
    where no source view sees the point."""

    def __init__(self, config: LiftingConfig, feature_dim: int):
        super().__init__()
        self.config = config
        width = 3 + feature_dim
        in_dim = width if config.view_aggregation == "single" else 2 * width
        self.linear = xavier_linear(in_dim, config.point_dim)

    def forward(self, samples: ViewSamples, keep: Tensor | None = None) -> Tensor:
        """keep [B, N] bool: points whose lifted feature survives random-projection masking (None = all)."""
        values = samples.values
        weights = samples.visible.to(values.dtype)[..., None]  # [B, V, N, 1]
        if self.config.view_aggregation == "single":  # one view: SlotLifter.encode_scene checks it
            lifted = self.linear(values[:, 0]) * weights[:, 0]
        else:
            lifted = self.linear(_visible_mean_and_variance(values, weights))
            lifted = lifted * (weights.sum(dim=1) > 0).to(lifted.dtype)
        if keep is not None:
            lifted = lifted * keep[..., None].to(lifted.dtype)
        return lifted


def _visible_mean_and_variance(values: Tensor, weights: Tensor) -> Tensor:
    """values [B, V, N, C], weights [B, V, N, 1] -> [B, N, 2C]; zeros where no view is visible."""
    count = weights.sum(dim=1).clamp(min=1.0)
    mean = (weights * values).sum(dim=1) / count
    variance = (weights * (values - mean[:, None]) ** 2).sum(dim=1) / count
    return torch.cat([mean, variance], dim=-1)
