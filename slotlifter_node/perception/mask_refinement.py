"""Snap the rendered slot probabilities of a camera's view to the edges of the camera's image.

The model lifts its features from maps at half the target resolution, so the partition it
renders is right inside objects and blurred across their borders: on the val views two thirds
of the wrong foreground pixels lie on an object boundary (`tools/boundary_errors.py`). The
camera image itself shows those borders. This stage is a fully connected CRF (Krähenbühl and
Koltun, NeurIPS 2011) cut to a window: unary terms are the rendered probabilities, the Potts
pairwise term rewards a pixel for agreeing with nearby pixels of similar colour, and a few
mean-field steps approximate the posterior. No labels and nothing learned; it needs the image
the probabilities were rendered for, so it applies to the views a camera took. A view no camera
took (a novel view) gets the refined masks of the cameras that see its surface instead
(`probabilities_seen_from_sources`, `fuse_probabilities`). Where the rig measured depth, that surface
is the one the measurements put along the view's ray (`model.measured_depth.measured_surface_distance`), otherwise the
rendered one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor

from slotlifter_node.model.lifting import sample_maps
from slotlifter_node.model.measured_depth import SurfaceSearch, on_measured_surface
from slotlifter_node.types import SourceViews


@dataclass(frozen=True)
class MaskRefinement:
    """Settings of the mean-field pass; pixel units are those of the image refined.

    The defaults were chosen on val scenes 10-39 (64x64 views, the shipped checkpoint), FG-ARI
    0.665 unrefined: 0.844 with these; colour sigma 0.05 / 0.1 / 0.14 gave 0.834 / 0.819 / 0.773,
    position sigma 2 / 4 (colour 0.05) 0.818 / 0.840, weight 5 / 10 0.840 / 0.839, 10 iterations
    (colour 0.05) 0.838 against 0.834 with 5. Guiding by the rendered depth as well (a fourth
    channel) did not help (0.814 against 0.817 at colour sigma 0.1). Session 12 of the model card.
    """

    position_sigma: float = 3.0
    """Pixels: how far the pairwise term reaches (the window spans 2 sigma each side)."""
    colour_sigma: float = 0.07
    """RGB in [0, 1]: colour differences well above this cut the pairwise term off."""
    weight: float = 3.0
    """Strength of the pairwise term against the rendered probabilities."""
    iterations: int = 5
    source_tolerance: float = 0.4
    """Model units: a surface point of a novel view takes a source view's refined probabilities
    where that view rendered a distance to it within this of the true one (otherwise the view sees
    something else there). Chosen on val scenes 0-9 (64 samples per ray, the shipped checkpoint,
    session 17 of the model card): NV-FG-ARI 0.793 unrefined, 0.809 / 0.806 / 0.813 / 0.824 / 0.819
    at 0.05 / 0.1 / 0.2 / 0.4 / 0.8, 0.819 with any distance; replacing the novel view's own
    probabilities by the sources' instead of multiplying them gave 0.765-0.795. Used where the
    source views carry no measured depth (or `measured_surfaces` is off)."""
    measured_surfaces: bool = True
    """Where the source views carry measured depth, carry their masks to the surface the
    measurements put along a novel view's ray (`model.measured_depth.measured_surface_distance`), not to the rendered
    depth, whose object silhouettes are blurred. Val scenes 10-39, 64 samples per ray, the session
    33 file (`tools/refinement_sweep.py`, session 34 of the model card): NV-FG-ARI 0.800 unrefined,
    0.792 through the rendered depth, 0.841 through the measured surface; 0.841 too when the search
    starts from the true depth instead of the rendered one."""
    surface_window: float = SurfaceSearch.window
    surface_tolerance: float = SurfaceSearch.tolerance
    surface_step: float = SurfaceSearch.step
    free_space_margin: float = SurfaceSearch.free_space_margin
    """`surface_search`'s settings."""

    def __post_init__(self) -> None:
        for name in ("position_sigma", "colour_sigma", "weight", "source_tolerance", "surface_window", "surface_tolerance", "surface_step", "free_space_margin"):
            if not getattr(self, name) > 0:
                raise ValueError(f"MaskRefinement.{name} must be positive, got {getattr(self, name)}")
        if self.iterations < 1:
            raise ValueError(f"MaskRefinement.iterations must be at least 1, got {self.iterations}")

    @property
    def surface_search(self) -> SurfaceSearch:
        return SurfaceSearch(self.surface_window, self.surface_tolerance, self.surface_step, self.free_space_margin)

    @property
    def radius(self) -> int:
        # 2 sigma, not the 2.5 the settings were searched with: the same val FG-ARI (0.897 / 0.843
        # on scenes 0-9 / 10-39, against 0.897 / 0.844) at 2.6x the speed
        return math.ceil(2 * self.position_sigma)


def refine_probabilities(probs: Tensor, image: Tensor, refinement: MaskRefinement) -> Tensor:
    """probs [V, K, H, W] slot probabilities (summing to 1 over K), image [V, 3, H, W] RGB in
    [0, 1] of the same pixels -> refined probabilities [V, K, H, W]."""
    if probs.shape[0] != image.shape[0] or probs.shape[-2:] != image.shape[-2:]:
        raise ValueError(f"probabilities {tuple(probs.shape)} and image {tuple(image.shape)} must cover the same views and pixels")
    radius = refinement.radius
    offsets = [(dy, dx) for dy in range(-radius, radius + 1) for dx in range(-radius, radius + 1) if (dy, dx) != (0, 0)]
    affinities = [_affinity(image.float(), dy, dx, refinement) for dy, dx in offsets]
    unary = torch.log(probs.float().clamp_min(1e-6))
    refined = torch.softmax(unary, dim=1)
    for _ in range(refinement.iterations):
        padded = F.pad(refined, (radius,) * 4)
        message = torch.zeros_like(refined)
        for (dy, dx), affinity in zip(offsets, affinities):
            message += _shifted(padded, radius, dy, dx) * affinity
        refined = torch.softmax(unary + refinement.weight * message, dim=1)
    return refined


def _affinity(image: Tensor, dy: int, dx: int, refinement: MaskRefinement) -> Tensor:
    """[V, 3, H, W] -> [V, 1, H, W] Gaussian weight between each pixel and its neighbour at
    (dy, dx); 0 where that neighbour lies outside the image."""
    radius, (height, width) = refinement.radius, image.shape[-2:]
    neighbour = _shifted(F.pad(image, (radius,) * 4, mode="replicate"), radius, dy, dx)
    colour_distance = (neighbour - image).square().sum(dim=1, keepdim=True)
    affinity = torch.exp(-(dy * dy + dx * dx) / (2 * refinement.position_sigma**2) - colour_distance / (2 * refinement.colour_sigma**2))
    inside = torch.zeros(height, width, dtype=image.dtype, device=image.device)
    inside[max(0, -dy) : height - max(0, dy), max(0, -dx) : width - max(0, dx)] = 1.0
    return affinity * inside


def _shifted(padded: Tensor, radius: int, dy: int, dx: int) -> Tensor:
    """[V, C, H + 2r, W + 2r] padded by r -> [V, C, H, W]: each pixel's neighbour at (dy, dx)."""
    height, width = padded.shape[-2] - 2 * radius, padded.shape[-1] - 2 * radius
    return padded[..., radius + dy : radius + dy + height, radius + dx : radius + dx + width]


def probabilities_seen_from_sources(points: Tensor, source: SourceViews, probs: Tensor, distance: Tensor, tolerance: float) -> tuple[Tensor, Tensor]:
    """What the source views' masks say about surface points.

    points [B, N, 3] model units (e.g. a view's pixels at its rendered depth); probs [B, V, K, h, w]
    the source views' (refined) slot probabilities; distance [B, V, h, w] the distance each of
    their pixels rendered along its ray, model units.
    Returns the mean probabilities [B, N, K] over the views that see each point - in front of the
    view, inside its image, and rendered there within `tolerance` of the point's true distance,
    so a view that sees an occluder there does not count - and seen [B, N] bool (some view does).
    """
    (sampled, rendered), visible, _ = sample_maps(points, source, [probs, distance[:, :, None]])  # [B, V, N, K], [B, V, N, 1]
    true_distance = (points[:, None] - source.cam_to_world[:, :, None, :3, 3]).norm(dim=-1)  # [B, V, N]
    return _mean_over_agreeing_views(sampled, visible & ((rendered[..., 0] - true_distance).abs() < tolerance))


def probabilities_seen_on_measured_surfaces(points: Tensor, source: SourceViews, probs: Tensor, tolerance: float) -> tuple[Tensor, Tensor]:
    """As `probabilities_seen_from_sources`, with the views that measured a surface within
    `tolerance` (model units of z-depth) of each point agreeing, instead of those that rendered one."""
    (sampled,), agrees = on_measured_surface(points, source, tolerance, [probs])
    return _mean_over_agreeing_views(sampled, agrees)


def _mean_over_agreeing_views(sampled: Tensor, agrees: Tensor) -> tuple[Tensor, Tensor]:
    """sampled [B, V, N, K], agrees [B, V, N] bool -> mean [B, N, K] over the agreeing views, and
    [B, N] bool: some view agrees."""
    weights = agrees.to(sampled.dtype)[..., None]
    count = weights.sum(dim=1)  # [B, N, 1]
    return (weights * sampled).sum(dim=1) / count.clamp(min=1.0), count[..., 0] > 0


def fuse_probabilities(own: Tensor, seen: Tensor, seen_mask: Tensor) -> Tensor:
    """own, seen [..., K] slot probabilities, seen_mask [...] bool -> [..., K]: own x seen,
    renormalised, where seen_mask holds, own elsewhere. The floor keeps a slot both sides give
    almost nothing from zeroing the product when they disagree completely."""
    product = own * (seen + 1e-3)
    fused = product / product.sum(dim=-1, keepdim=True)
    return torch.where(seen_mask[..., None], fused, own)
