"""Volume rendering (spec section 3). No parameters: a pure function of densities and colours."""

from __future__ import annotations

import torch
from torch import Tensor

from slotlifter_node.model.sampling import segment_lengths
from slotlifter_node.types import RenderOutput

_SLOT_EPS = 1e-8


def compositing_weights(density: Tensor, t: Tensor, near: Tensor, far: Tensor, spacing_scale: float) -> Tensor:
    """density, t [B, R, P]; near, far [B, R] -> weights [B, R, P] = alpha_i * T_i.

    alpha = 1 - exp(-sigma * delta * scale). The transmittance T_i = prod_{j<i} (1 - alpha_j) is
    computed as exp(-cumulative optical depth), the same product without its underflow.
    """
    optical_depth = density * segment_lengths(t, near, far) * spacing_scale
    alpha = 1.0 - torch.exp(-optical_depth)
    depth_before = torch.cumsum(optical_depth, dim=-1) - optical_depth  # exclusive cumsum
    return alpha * torch.exp(-depth_before)


def composite(weights: Tensor, colour: Tensor | None, slot_weights: Tensor, t: Tensor, far: Tensor) -> RenderOutput:
    """Per-ray images from per-point quantities.

    weights, t [B, R, P]; colour [B, R, P, 3] or None (then rgb is None); slot_weights [B, R, P, K+1] (index 0 = empty slot);
    far [B, R]. Rays that hit nothing get depth `far`; slot_probs are the weight-averaged object
    and background slot weights, renormalised over those K slots (uniform on empty rays).
    """
    opacity = weights.sum(dim=-1)
    rgb = None if colour is None else (weights[..., None] * colour).sum(dim=-2)
    depth = (weights * t).sum(dim=-1) + (1.0 - opacity) * far
    slot_mass = (weights[..., None] * slot_weights[..., 1:]).sum(dim=-2) + _SLOT_EPS
    slot_probs = slot_mass / slot_mass.sum(dim=-1, keepdim=True)
    return RenderOutput(rgb=rgb, depth=depth, opacity=opacity, slot_probs=slot_probs)
