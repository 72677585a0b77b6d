"""The one place where metric world coordinates meet the model's normalised units.

The model's positional embedding and its background box assume a scene of about [-1, 1]^3
(the uORF data's convention). Real rigs are metric, so every frame set is mapped into model
units by the workspace box of its rig file, and every output is mapped back before it leaves
the perception pipeline. Nothing else scales coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor


@dataclass(frozen=True)
class SceneBox:
    """An axis-aligned workspace in world metres.

    center: (3,) box centre in the world frame, metres.
    half_extent: metres from the centre that map to 1.0 model unit (the same on every axis,
        so that angles and ray directions are unchanged).
    """

    center: tuple[float, float, float]
    half_extent: float

    def __post_init__(self) -> None:
        if not self.half_extent > 0:
            raise ValueError(f"SceneBox.half_extent must be positive, got {self.half_extent}")

    @property
    def scale(self) -> float:
        """Model units per metre."""
        return 1.0 / self.half_extent

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: which world points (N, 3) lie inside the box."""
        return np.all(np.abs(points - np.asarray(self.center)) <= self.half_extent, axis=-1)

    def points_to_model(self, points: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """World points [..., 3] (metres) -> model units."""
        return (points - _like(self.center, points)) * self.scale

    def points_to_world(self, points: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """Model-unit points [..., 3] -> world metres."""
        return points / self.scale + _like(self.center, points)

    def pose_to_model(self, cam_to_world: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """[..., 4, 4] metric cam_to_world -> the same pose in model units (rotation unchanged)."""
        pose = cam_to_world.clone() if isinstance(cam_to_world, Tensor) else cam_to_world.copy()
        pose[..., :3, 3] = self.points_to_model(cam_to_world[..., :3, 3])
        return pose

    def distance_to_world(self, distance: np.ndarray | Tensor) -> np.ndarray | Tensor:
        """Model-unit lengths (depth along a ray) -> metres."""
        return distance / self.scale

    def distance_to_model(self, distance: np.ndarray | Tensor) -> np.ndarray | Tensor:
        return distance * self.scale


def _like(values, reference):
    if isinstance(reference, Tensor):
        return torch.as_tensor(values, dtype=reference.dtype, device=reference.device)
    return np.asarray(values, dtype=np.float64)
