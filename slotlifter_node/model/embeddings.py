"""Positional embedding of sample points and ray directions (spec section 2)."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from slotlifter_node.model.attention import xavier_linear


def fourier_features(x: Tensor, num_frequencies: int) -> Tensor:
    """[..., C] -> [..., C * 2 * F]: sin and cos of x * 2^0 .. 2^(F-1) (no pi factor, as the reference)."""
    frequencies = 2.0 ** torch.arange(num_frequencies, device=x.device, dtype=x.dtype)
    angles = (x[..., :, None] * frequencies).flatten(-2)  # [..., C*F]
    return torch.cat([angles.sin(), angles.cos()], dim=-1)


class PointEmbedding(nn.Module):
    """E_p = Linear(concat(PE(p), PE(d))): 60 + 60 -> D at 10 frequencies."""

    def __init__(self, num_frequencies: int, out_dim: int):
        super().__init__()
        self.num_frequencies = num_frequencies
        self.linear = xavier_linear(2 * 3 * 2 * num_frequencies, out_dim)

    def forward(self, points: Tensor, directions: Tensor) -> Tensor:
        """points, directions [..., 3] (model units, unit vectors) -> [..., D]."""
        features = torch.cat([fourier_features(points, self.num_frequencies), fourier_features(directions, self.num_frequencies)], dim=-1)
        return self.linear(features)
