"""Stage contracts: the typed tensors that flow between the model's stages.

Dimension legend (used in every shape comment of the project):
    B  scenes in a batch          V  source views (cameras) per scene
    K  object slots (the learned empty slot is extra, index 0 of `slots`)
    R  rays                       P  points per ray
    S  slot width                 D  point-feature width        D_f  encoder feature width
    H x W  image size             h x w  feature-map size (H/4 x W/4)

Coordinates: OpenCV camera convention (see `geometry.camera`); inside the model every position
is in *model units*, the scene box of `geometry.scene_box.SceneBox` mapped to about [-1, 1]^3.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor


@dataclass(frozen=True)
class SourceViews:
    """The calibrated input views of a batch of scenes.

    images: [B, V, 3, H, W] RGB in [0, 1].
    intrinsics: [B, V, 3, 3] pixels, for the H x W images.
    cam_to_world: [B, V, 4, 4] in model units.
    view_mask: [B, V] bool; False marks a padded (absent) view, ignored everywhere.
    depth: [B, V, H, W] measured z-depth along each optical axis, model units, NaN where there is
        none; or None (no view has depth). Read by encoders with `depth_input`, the decoder's
        `free_space_margin` and `occlusion_margin`, and training's slot guidance.
    """

    images: Tensor
    intrinsics: Tensor
    cam_to_world: Tensor
    view_mask: Tensor
    depth: Tensor | None = None

    @property
    def batch_size(self) -> int:
        return self.images.shape[0]

    @property
    def num_views(self) -> int:
        return self.images.shape[1]

    @property
    def image_size(self) -> tuple[int, int]:
        """(H, W)."""
        return self.images.shape[-2], self.images.shape[-1]

    def to(self, device: torch.device | str) -> "SourceViews":
        depth = None if self.depth is None else self.depth.to(device)
        return SourceViews(*(t.to(device) for t in (self.images, self.intrinsics, self.cam_to_world, self.view_mask)), depth)


@dataclass(frozen=True)
class Rays:
    """Target rays to render.

    origins: [B, R, 3] model units.
    directions: [B, R, 3] unit vectors.
    near, far: [B, R] distances along the ray, model units.
    """

    origins: Tensor
    directions: Tensor
    near: Tensor
    far: Tensor

    @property
    def num_rays(self) -> int:
        return self.origins.shape[1]

    def slice(self, start: int, stop: int) -> "Rays":
        return Rays(self.origins[:, start:stop], self.directions[:, start:stop], self.near[:, start:stop], self.far[:, start:stop])

    def to(self, device: torch.device | str) -> "Rays":
        return Rays(*(t.to(device) for t in (self.origins, self.directions, self.near, self.far)))


@dataclass(frozen=True)
class SceneEncoding:
    """What `SlotLifter.encode_scene` computes once per frame set.

    slots: [B, K+1, S]; index 0 is the learned empty slot, 1 the background slot (by the
        locality constraint), 2..K the objects.
    features: [B, V, D_f, h, w] shared encoder feature maps.
    attention: [B, K, V, h, w] slot-attention weights of the last iteration (for pictures).
    source: the source views the encoding came from.
    detail: [B, V, D_f, 2h, 2w] the encoder's detail map (`encoder.detail_map`), else None.
    """

    slots: Tensor
    features: Tensor
    attention: Tensor
    source: SourceViews
    detail: Tensor | None = None


@dataclass(frozen=True)
class RenderOutput:
    """Volume-rendered result per ray.

    rgb: [B, R, 3] in [0, 1]; None when rendered without colour (`render_rays(with_colour=False)`).
    depth: [B, R] expected distance along the ray (model units), background at `far`.
    opacity: [B, R] accumulated weight in [0, 1].
    slot_probs: [B, R, K] per object/background slot (empty slot excluded), sums to 1.
    coarse: the coarse pass's output when coarse-to-fine sampling is on, else None.
    """

    rgb: Tensor | None
    depth: Tensor
    opacity: Tensor
    slot_probs: Tensor
    coarse: "RenderOutput | None" = None


@dataclass(frozen=True)
class LocalityBox:
    """The locality constraint's box (model units): points outside it may be mapped only to the
    empty slot (0) or the background slot (1), so slot 1 learns the background (uORF).

    half_extent: the box is |x|, |y|, |z| <= half_extent (the paper: 0.64 on the uORF data).
    floor: optional lowest height inside the box. On a tabletop, a floor just above the table top
        puts the table itself outside, so the background slot owns it from the first step.
    """

    half_extent: float
    floor: float | None = None

    def outside(self, points: Tensor) -> Tensor:
        """points [..., 3] -> [...] bool, True outside the box."""
        beyond = (points.abs() > self.half_extent).any(dim=-1)
        return beyond if self.floor is None else beyond | (points[..., 2] < self.floor)
