"""Slot guidance: an optional training-only loss on slot attention's token partition.

Why: on a CPU budget the reconstruction loss alone leaves every slot the same ("one grey slot
per scene"): with identical slots the decoder's point-slot mapping is uniform, so every slot
gets the same gradient and nothing breaks the symmetry. This loss acts on the attention maps
of slot attention directly, with no labels, only what an RGB-D rig measures at training time:

- background: tokens whose surface point lies outside the locality box (the table, the room,
  or no surface at all) should go to the background slot, the others should not - the same
  box the decoder's locality constraint uses, so both agree which slot is the background;
- objects: among the object slots, the partition of the remaining tokens should be compact in
  colour and 3D position (the soft k-means distortion), which on a tabletop is what objects are;
- rendering (`render_guidance_loss`): the slot a rendered ray ends in should be the slot that
  holds its surface point in the source views that see it - so the 3D decoder inherits the
  partition instead of waiting for reconstruction alone to discover one;
- distillation (`attention_distill_loss`, optional): the reverse, slot attention follows the
  rendered partition.

Off (weight 0) in every paper preset.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from slotlifter_node.geometry.rays import depth_points, pixel_rays
from slotlifter_node.model.lifting import sample_maps
from slotlifter_node.types import LocalityBox, SourceViews

_EPS = 1e-6
# added to each slot's mass share before the square root, so its gradient stays finite at an empty slot
_USAGE_OFFSET = 1e-4


def token_targets(source: SourceViews, token_size: tuple[int, int]) -> tuple[Tensor, Tensor]:
    """What each encoder token sees: its mean colour and its surface point.

    source: [B, V, ...] views with their depth (`source.depth`, NaN = none); token_size: (h, w) of the feature map. Returns colour [B, V*h*w, 3] and points
    [B, V*h*w, 3] in model units (NaN where the token's centre pixel has no surface).
    """
    height, width = token_size
    batch, views = source.batch_size, source.num_views
    colour = F.adaptive_avg_pool2d(source.images.flatten(0, 1), token_size)  # [B*V, 3, h, w]
    colour = colour.unflatten(0, (batch, views)).permute(0, 1, 3, 4, 2).reshape(batch, -1, 3)
    # one pixel near each token's centre, not a mean: averaging depths across an object's edge
    # puts points in mid-air; the ray goes through that same pixel, so the point is exact
    full_height, full_width = source.image_size
    rows = ((torch.arange(height) + 0.5) * full_height / height).long()
    cols = ((torch.arange(width) + 0.5) * full_width / width).long()
    z = _measured_depth(source)[:, :, rows][..., cols].reshape(batch, views, -1)
    pixels = torch.stack(torch.meshgrid(cols + 0.5, rows + 0.5, indexing="xy"), dim=-1).reshape(-1, 2)
    origins, directions = pixel_rays(source.intrinsics, source.cam_to_world, pixels.to(source.intrinsics))  # [B, V, h*w, 3]
    points = depth_points(origins, directions, source.cam_to_world, z)
    return colour, points.reshape(batch, -1, 3)


def _measured_depth(source: SourceViews) -> Tensor:
    """[B, V, H, W] the views' z-depth: guidance is built from what an RGB-D rig measures."""
    if source.depth is None:
        raise ValueError("slot guidance needs the source views' depth (SourceViews.depth is None)")
    return source.depth


def slot_guidance_loss(
    attention: Tensor, source: SourceViews, box: LocalityBox, position_weight: float, slot_cost: float = 0.0
) -> Tensor:
    """attention: [B, K, V, h, w] slot attention's last-iteration weights (softmax over the K
    slots, slot 0 the background); source: the views, with their depth. Returns a scalar: background BCE plus
    the object slots' colour-and-position distortion plus `slot_cost` times their usage."""
    batch, num_slots, views, height, width = attention.shape
    colour, points = token_targets(source, (height, width))
    weights = attention.reshape(batch, num_slots, -1)  # [B, K, N]
    real = source.view_mask[:, :, None].expand(-1, -1, height * width).reshape(batch, -1)
    background = ~torch.isfinite(points).all(dim=-1) | box.outside(torch.nan_to_num(points, nan=0.0))
    background_weight = weights[:, 0].clamp(_EPS, 1.0 - _EPS)
    bce = F.binary_cross_entropy(background_weight, background.to(weights.dtype), reduction="none")
    background_loss = (bce * real).sum() / real.sum().clamp(min=1)
    objects = real & ~background
    features = torch.cat([colour, position_weight * torch.nan_to_num(points, nan=0.0)], dim=-1)  # [B, N, 6]
    share = _object_share(weights[:, 1:], objects)
    loss = background_loss + _distortion(share, features, objects)
    return loss if slot_cost == 0 else loss + slot_cost * slot_usage(share, objects)


def _object_share(weights: Tensor, mask: Tensor) -> Tensor:
    """weights [B, K, N] renormalised over the K slots, zero on tokens outside mask [B, N]."""
    return weights / weights.sum(dim=1, keepdim=True).clamp(min=_EPS) * mask[:, None].to(weights.dtype)


def slot_usage(share: Tensor, mask: Tensor) -> Tensor:
    """How many slots a scene's object tokens are spread over, as a soft count: the sum over
    slots of sqrt(mass share), averaged over the scenes that have object tokens. 1 for one slot,
    sqrt(n) for n equal ones; concave, so halving an object costs more than it did whole, and
    two objects merged into one slot save the same - k-means distortion sets the balance.

    share [B, K, N] (see `_object_share`); mask [B, N] bool."""
    tokens = mask.sum(dim=-1)  # [B]
    mass = share.sum(dim=-1) / tokens.clamp(min=1)[:, None]  # [B, K], sums to 1 per scene
    has_objects = tokens > 0
    usage = ((mass + _USAGE_OFFSET).sqrt() - _USAGE_OFFSET**0.5).sum(dim=-1)  # an empty slot counts 0
    return (usage * has_objects).sum() / has_objects.sum().clamp(min=1)


def _distortion(share: Tensor, features: Tensor, mask: Tensor) -> Tensor:
    """Soft k-means distortion of the masked tokens under the slots' shares (`_object_share`).

    share [B, K, N]; features [B, N, C]; mask [B, N] bool. 0 when no token is masked in."""
    centroids = share @ features / share.sum(dim=-1, keepdim=True).clamp(min=_EPS)  # [B, K, C]
    squared = ((features[:, None] - centroids[:, :, None]) ** 2).sum(dim=-1)  # [B, K, N]
    return (share * squared).sum() / mask.sum().clamp(min=1)


def surface_attention(
    attention: Tensor, rays_origins: Tensor, rays_directions: Tensor, target_depth: Tensor, source: SourceViews,
    tolerance: float,
) -> tuple[Tensor, Tensor]:
    """Slot attention's weights at each ray's true surface point, averaged over the source views
    that see it (their own depth there is within `tolerance` model units of the point's).

    attention [B, K, V, h, w]; rays_origins, rays_directions [B, R, 3]; target_depth [B, R]
    distance along the ray (NaN = none); source: the views, with their depth. Returns weights
    [B, R, K] (summing to 1 where valid) and valid [B, R] bool: the ray has a surface that some
    source view sees.
    """
    points = rays_origins + torch.nan_to_num(target_depth, nan=0.0)[..., None] * rays_directions  # [B, R, 3]
    maps = [attention.transpose(1, 2), torch.nan_to_num(_measured_depth(source), nan=-1.0)[:, :, None]]
    (weights, seen_depth), visible, point_z = sample_maps(points, source, maps)  # [B, V, R, K], [B, V, R, 1], [B, V, R]
    visible = visible & ((seen_depth[..., 0] - point_z).abs() < tolerance) & torch.isfinite(target_depth)[:, None]
    share = visible.to(weights.dtype)[..., None]
    count = share.sum(dim=1)  # [B, R, 1]
    mean = (share * weights).sum(dim=1) / count.clamp(min=1.0)
    return mean / mean.sum(dim=-1, keepdim=True).clamp(min=_EPS), count[..., 0] > 0


def render_guidance_loss(slot_probs: Tensor, surface: Tensor, valid: Tensor) -> Tensor:
    """Cross-entropy of the rendered slot probabilities [B, R, K] against slot attention's
    (detached) weights at the rays' surface points (`surface_attention`: surface [B, R, K],
    valid [B, R]): the decoder inherits slot attention's partition."""
    return _cross_entropy(surface.detach(), slot_probs, valid)


def attention_distill_loss(slot_probs: Tensor, surface: Tensor, valid: Tensor) -> Tensor:
    """The other way round: slot attention's weights at the surface points follow the
    (detached) rendered slot probabilities. Why: once the slots have separated, the decoder
    renders a better partition than slot attention's own (model card, session 6), so slot
    attention may learn from it. Shapes as in `render_guidance_loss`."""
    return _cross_entropy(slot_probs.detach(), surface, valid)


def _cross_entropy(target: Tensor, predicted: Tensor, valid: Tensor) -> Tensor:
    """Mean over the valid [B, R] rays of -sum_k target log predicted ([B, R, K] each)."""
    cross_entropy = -(target.float() * torch.log(predicted.float().clamp(min=_EPS))).sum(dim=-1)
    return (cross_entropy * valid).sum() / valid.sum().clamp(min=1)
