"""What the rig's measured depth says about points: empty in front of a measured surface, hidden behind it.

An RGB-D rig measures, for every source pixel, how far the first surface is. The radiance field's
density is learned and blurs at object silhouettes (a halo of density beside every object), and
colour blending cannot tell a view that sees a point from one whose pixel there shows an occluder
(a ghost of the occluder on the surface behind it). The measured depth answers both. Not in the
paper, which has RGB only.
"""

from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor

from slotlifter_node.model.lifting import sample_maps
from slotlifter_node.types import SourceViews

# Where a view measured nothing (NaN: a sensor's hole, or nothing within range) neither test changes
# anything: the depth that stands in for it puts no point in front of it and none behind it.
_NOTHING_IN_FRONT = -1.0e4
_NOTHING_BEHIND = 1.0e4


def measured_free_space(points: Tensor, source: SourceViews, margin: float) -> Tensor:
    """points [B, N, 3] (model units) -> [B, N] bool: some source view sees the point more than
    `margin` (model units of z-depth) in front of the nearest surface it measured within a pixel of
    the point's projection. The nearest of a pixel's 3x3 neighbourhood, so that an object's own
    silhouette is never carved away by the farther surface beside it; pixels without a measurement
    (a real sensor's hole is unknown, not empty) and their neighbours carve nothing."""
    visible, z, nearest = _nearest_measured(points, source, _NOTHING_IN_FRONT)
    return (visible & (z < nearest - margin)).any(dim=1)


def measured_occlusion(points: Tensor, source: SourceViews, margin: float) -> Tensor:
    """points [B, N, 3] -> [B, V, N] bool: view v measured a surface more than `margin` nearer than
    the point within a pixel of its projection, so its pixels there may show the occluder. Pixels
    without a measurement occlude nothing (in simulation they are the room past the table, whose
    colour the blend must keep); a measured neighbour still does."""
    visible, z, nearest = _nearest_measured(points, source, _NOTHING_BEHIND)
    return visible & (z > nearest + margin)


def _nearest_measured(points: Tensor, source: SourceViews, unmeasured: float) -> tuple[Tensor, Tensor, Tensor]:
    """points [B, N, 3] -> visible [B, V, N] (as `lifting.sample_maps`), the points' z-depth in
    each view [B, V, N], and the nearest depth measured in the 3x3 pixels around each projection
    [B, V, N] (bilinear between pixels of the min-filtered map), `unmeasured` standing in for NaN."""
    if source.depth is None:
        raise ValueError("measured depth: the source views carry no depth (SourceViews.depth is None)")
    depth = source.depth.to(points.dtype).nan_to_num(nan=unmeasured)  # [B, V, H, W]
    nearest = -F.max_pool2d(-depth.flatten(0, 1)[:, None], kernel_size=3, stride=1, padding=1)
    (measured,), visible, z = sample_maps(points, source, [nearest.unflatten(0, depth.shape[:2])])
    return visible, z, measured[..., 0]
