"""Slot masks read at the measured surface, not blended along the whole ray.

Volume rendering gives a pixel the slot probabilities of every sample along its ray, weighted by
the rendered density. Where that density is blurred - at an object's silhouette, where an object
stands on the table - the pixel's mask mixes what lies in front of, on and behind the surface.
A camera with depth has measured where its ray meets the surface, and a view no camera took gets
that surface from the source views' measurements (`model.measured_depth.measured_surface_distance`).
Rendering the slot field only over a short segment around it reads the slots where the surface
is. Inside the training's locality box, as every training step rendered (object slots own
nothing below a floor just above the table), the table's points fall to the background slot
instead of to whichever object's logits happen to be largest there: the model never learned
object logits below the floor.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from slotlifter_node.config import TrainConfig
from slotlifter_node.model.measured_depth import SurfaceSearch
from slotlifter_node.types import LocalityBox, Rays, SceneEncoding


@dataclass(frozen=True)
class SurfaceMasks:
    """Where and how densely the segment around a measured surface is rendered (model units).

    Chosen on val scenes 10-99 (the shipped checkpoint, whole rays at 64 samples; session 35 of the
    model card) as the setting with the most FG-ARI + NV-FG-ARI among those that lower none of the
    six segmentation scores: FG-ARI / ARI / mIoU / NV-FG-ARI / NV-ARI / NV-mIoU 0.797 / 0.847 /
    0.548 / 0.776 / 0.801 / 0.515 along whole rays, 0.813 / 0.943 / 0.673 / 0.794 / 0.828 / 0.540
    with these; a box floor 5 mm above the table gave 0.824 / 0.855 / 0.569 / 0.806 / 0.793 / 0.509
    (3 mm, 0.02 wide: less ARI still; val 10-39, session 34).
    """

    half_width: float = 0.05
    """The segment spans this either side of the measured surface."""
    points: int = 16
    """Samples per ray on the segment."""
    locality_box: bool = True
    """Render inside the training's locality box (`TrainConfig.background_box`)."""
    box_floor: float | None = None
    """The box's floor (`LocalityBox.floor`); None: the training's (`TrainConfig.background_floor`;
    `tabletop-small`'s lies 1 cm above the simulated table top)."""
    search: SurfaceSearch = SurfaceSearch()
    """How a view no camera took finds the measured surface along its rays."""
    novel_views: bool = True
    """Read the views no camera took at the surface `search` finds too; False leaves them on whole rays and reads the
    segment only where a camera measured the surface. Why: the searched surface is off at exactly the silhouettes
    NV-FG-ARI is decided on (the tabletop file, val scenes 40-69: NV-FG-ARI 0.878 on whole rays, 0.854 at the surface;
    models/slotlifter-tabletop.md, session 61)."""

    def __post_init__(self) -> None:
        if not self.half_width > 0 or self.points < 1:
            raise ValueError(f"SurfaceMasks: need half_width > 0 and points >= 1, got {self.half_width}, {self.points}")

    def box(self, train: TrainConfig) -> LocalityBox | None:
        """The locality box to render in, for a model trained with `train`."""
        if not self.locality_box:
            return None
        return LocalityBox(train.background_box, train.background_floor if self.box_floor is None else self.box_floor)


@dataclass(frozen=True, eq=False)
class SurfaceRenderer:
    """Renders slot probabilities on segments around measured surfaces (`SurfaceMasks`).

    model: the model sampling `masks.points` per ray (`SlotLifter.with_points_per_ray`);
    box: the locality box it renders in (`SurfaceMasks.box`).
    """

    model: torch.nn.Module
    masks: SurfaceMasks
    box: LocalityBox | None

    @classmethod
    def of(cls, model, train: TrainConfig, masks: SurfaceMasks) -> "SurfaceRenderer":
        """For `model` (eval mode), trained with `train`."""
        return cls(model.with_points_per_ray(masks.points), masks, masks.box(train))

    @torch.no_grad()
    def slot_probabilities(
        self, encoding: SceneEncoding, origins: Tensor, directions: Tensor, distance: Tensor, found: Tensor, rendered: Tensor, chunk_size: int
    ) -> Tensor:
        """Slot probabilities [N, K] of N rays of one encoded scene (origins, directions [N, 3]
        model units, unit directions): rendered on the segment around `distance` [N] where `found`
        [N] (a measured surface is there), `rendered` [N, K] (the whole ray's) elsewhere."""
        probs = rendered.clone()
        if not found.any():
            return probs
        half_width, distance = self.masks.half_width, distance[found]
        rays = Rays(origins[found][None], directions[found][None], (distance - half_width).clamp_min(0.0)[None], (distance + half_width)[None])
        output = self.model.render_rays(encoding, rays.to(encoding.slots.device), chunk_size=chunk_size, with_colour=False, background_box=self.box)
        probs[found] = output.slot_probs[0].to(probs)
        return probs
