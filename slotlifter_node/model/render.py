"""Volume rendering (spec section 3). No parameters: a pure function of densities and colours."""

from __future__ import annotations

import torch
from torch import Tensor

from slotlifter_node.model.decoder import BACKGROUND_SLOT
from slotlifter_node.model.sampling import segment_lengths
from slotlifter_node.types import RenderOutput

_SLOT_EPS = 1e-8
# probe rays' worth of weight (`backdrop_colour`) for a backdrop colour to count in full: one or
# two source pixels are too few to tell the backdrop from a surface rendered too far
BACKDROP_EVIDENCE = 2.0


def compositing_weights(density: Tensor, t: Tensor, near: Tensor, far: Tensor, spacing_scale: float) -> Tensor:
    """density, t [B, R, P]; near, far [B, R] -> weights [B, R, P] = alpha_i * T_i.

    alpha = 1 - exp(-sigma * delta * scale). The transmittance T_i = prod_{j<i} (1 - alpha_j) is
    computed as exp(-cumulative optical depth), the same product without its underflow.
    """
    optical_depth = density * segment_lengths(t, near, far) * spacing_scale
    alpha = 1.0 - torch.exp(-optical_depth)
    depth_before = torch.cumsum(optical_depth, dim=-1) - optical_depth  # exclusive cumsum
    return alpha * torch.exp(-depth_before)


def composite(
    weights: Tensor,
    colour: Tensor | None,
    slot_weights: Tensor,
    t: Tensor,
    far: Tensor,
    background: Tensor | None = None,
    unseen_fill: tuple[Tensor, Tensor] | None = None,
) -> RenderOutput:
    """Per-ray images from per-point quantities.

    weights, t [B, R, P]; colour [B, R, P, 3] or None (then rgb is None); slot_weights [B, R, P, K+1] (index 0 = empty slot);
    far [B, R]; background [B, R, 4]: the RGBA behind each ray, seen through what it leaves
    transparent and taken by its points near far (`beyond_far_weight`) as far as its alpha goes;
    None: none (black behind). unseen_fill: (RGBA [B, R, 4], unseen [B, R, P] bool): the colour
    that the points no source view sees take by their background-slot weight, as far as its alpha
    goes and fading out where the backdrop takes over (None: off). Rays that hit nothing get depth `far`; slot_probs are the weight-averaged object
    and background slot weights, renormalised over those K slots (uniform on empty rays).
    """
    opacity = weights.sum(dim=-1)
    at_far = beyond_far_weight(t, far[..., None]) if colour is not None else None  # [B, R, P]
    if colour is not None and unseen_fill is not None:
        fill, unseen = unseen_fill
        # near far a ray is on the backdrop, not the table: that colour is the backdrop reading's
        share = unseen.to(colour.dtype) * slot_weights[..., BACKGROUND_SLOT] * (1.0 - at_far) * fill[:, :, None, 3]
        colour = torch.lerp(colour, fill[:, :, None, :3], share[..., None])
    if colour is not None and background is not None:
        rgb_behind, alpha = background[..., :3], background[..., 3:]
        # what a ray renders near far is the backdrop: the same reading `backdrop_colour` makes of the source views
        colour = torch.lerp(colour, rgb_behind[:, :, None], at_far[..., None] * alpha[:, :, None])
    rgb = None if colour is None else (weights[..., None] * colour).sum(dim=-2)
    if rgb is not None and background is not None:
        rgb = rgb + (1.0 - opacity)[..., None] * alpha * rgb_behind
    depth = (weights * t).sum(dim=-1) + (1.0 - opacity) * far
    slot_mass = (weights[..., None] * slot_weights[..., 1:]).sum(dim=-2) + _SLOT_EPS
    slot_probs = slot_mass / slot_mass.sum(dim=-1, keepdim=True)
    return RenderOutput(rgb=rgb, depth=depth, opacity=opacity, slot_probs=slot_probs)


def beyond_far_weight(distance: Tensor, far: Tensor, onset: float = 0.9) -> Tensor:
    """How much a distance along a ray counts as "at the far bound", where the model puts what lies
    beyond its range: ((distance / far - onset) / (1 - onset))^2 clamped to [0, 1]; same shapes."""
    return ((distance / far - onset) / (1.0 - onset)).clamp(0.0, 1.0).square()


def backdrop_colour(depth: Tensor, far: Tensor, colours: Tensor, valid: Tensor) -> Tensor:
    """The colour of what lies beyond the rendering range, from probe rays of the source views.

    depth, far [B, R] rendered distance and far bound of each probe ray; colours [B, R, 3] what the
    source image shows at the ray's pixel; valid [B, R] bool (False: padded view) -> [B, 4] RGBA:
    the mean colour of the rays rendered near `far`, weighted by `beyond_far_weight`, and an alpha
    that reaches 1 once those weights sum to BACKDROP_EVIDENCE (0 where no ray shows a backdrop:
    then nothing is known of it, and rendering must not paint one).
    """
    return _probe_mean(beyond_far_weight(depth, far) * valid.to(depth.dtype), colours)


def background_slot_colour(depth: Tensor, far: Tensor, background_probs: Tensor, colours: Tensor, valid: Tensor) -> Tensor:
    """The colour the source views show on the background slot (the table), from the same probe
    rays as `backdrop_colour`: background_probs [B, R] each ray's background-slot probability;
    the rest as there -> [B, 4] RGBA, the mean weighted by that probability on the rays that are
    not at the far bound."""
    return _probe_mean(background_probs * (1.0 - beyond_far_weight(depth, far)) * valid.to(depth.dtype), colours)


def _probe_mean(weight: Tensor, colours: Tensor) -> Tensor:
    """weight [B, R], colours [B, R, 3] -> [B, 4]: the weighted mean colour and an alpha that
    reaches 1 once the weights sum to BACKDROP_EVIDENCE."""
    total = weight.sum(dim=1, keepdim=True)
    colour = (weight[..., None] * colours).sum(dim=1) / total.clamp(min=_SLOT_EPS)
    return torch.cat([colour, (total / BACKDROP_EVIDENCE).clamp(max=1.0)], dim=-1)
