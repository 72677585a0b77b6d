"""Where along each ray the model is evaluated: stratified samples and importance resampling.

Distances t are along unit ray directions, model units, sorted ascending per ray.
"""

from __future__ import annotations

import torch
from torch import Tensor


def stratified_samples(near: Tensor, far: Tensor, num_points: int, jitter: bool, generator: torch.Generator | None = None) -> Tensor:
    """near, far [B, R] -> t [B, R, P]: one sample in each of P equal bins, uniformly placed in
    its bin when `jitter` (training), at the bin centre otherwise (deterministic evaluation)."""
    steps = torch.arange(num_points, device=near.device, dtype=near.dtype)
    if jitter:
        offsets = torch.rand(near.shape + (num_points,), device=near.device, dtype=near.dtype, generator=generator)
    else:
        offsets = torch.full(near.shape + (num_points,), 0.5, device=near.device, dtype=near.dtype)
    bin_width = ((far - near) / num_points)[..., None]
    return near[..., None] + (steps + offsets) * bin_width


def segment_lengths(t: Tensor, near: Tensor, far: Tensor) -> Tensor:
    """t [B, R, P] -> delta [B, R, P]: each sample stands for the stretch between the midpoints to
    its neighbours, clipped to [near, far]; the lengths tile [near, far] exactly."""
    midpoints = 0.5 * (t[..., 1:] + t[..., :-1])
    edges = torch.cat([near[..., None], midpoints, far[..., None]], dim=-1)
    return edges[..., 1:] - edges[..., :-1]


def importance_samples(
    t: Tensor, weights: Tensor, near: Tensor, far: Tensor, num_points: int, jitter: bool, generator: torch.Generator | None = None
) -> Tensor:
    """Draw `num_points` more distances per ray from the piecewise-constant pdf that the coarse
    weights put on the segments of `t` (inverse-CDF sampling); no gradient flows through them.

    t, weights [B, R, P]; near, far [B, R]. Returns the union with t, sorted: [B, R, P + num_points].
    """
    with torch.no_grad():
        midpoints = 0.5 * (t[..., 1:] + t[..., :-1])
        edges = torch.cat([near[..., None], midpoints, far[..., None]], dim=-1)  # [B, R, P+1]
        pdf = weights + 1e-5  # a floor so rays with no density still sample everywhere
        pdf = pdf / pdf.sum(dim=-1, keepdim=True)
        cdf = torch.cat([torch.zeros_like(pdf[..., :1]), pdf.cumsum(dim=-1)], dim=-1).clamp(max=1.0)  # [B, R, P+1]
        if jitter:
            u = torch.rand(t.shape[:-1] + (num_points,), device=t.device, dtype=t.dtype, generator=generator)
        else:
            u = ((torch.arange(num_points, device=t.device, dtype=t.dtype) + 0.5) / num_points).expand(t.shape[:-1] + (num_points,))
        u = u.contiguous()
        upper = torch.searchsorted(cdf, u, right=True).clamp(1, cdf.shape[-1] - 1)
        lower = upper - 1
        cdf_low, cdf_high = cdf.gather(-1, lower), cdf.gather(-1, upper)
        edge_low, edge_high = edges.gather(-1, lower), edges.gather(-1, upper)
        fraction = ((u - cdf_low) / (cdf_high - cdf_low).clamp(min=1e-8)).clamp(0.0, 1.0)
        fine = edge_low + fraction * (edge_high - edge_low)
        return torch.sort(torch.cat([t, fine], dim=-1), dim=-1).values
