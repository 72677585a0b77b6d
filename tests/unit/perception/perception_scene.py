"""An analytic tabletop (a square table at z = 0 and spheres resting on it) for perception tests.

`KnownSceneModel` is a test double for the learned SlotLifter: it answers `encode_scene` /
`render_rays` with the exact depth, opacity and one-hot slot probabilities of this geometry, so
that the tests check the pipeline's geometry, masks and tracking, not a model's training.
Slot order can be permuted between calls, as a real model's slot order is arbitrary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from slotlifter_node.frames import CameraFrame, FrameSet
from slotlifter_node.geometry.camera import Camera, look_at
from slotlifter_node.geometry.scene_box import SceneBox
from slotlifter_node.model.presets import PRESETS
from slotlifter_node.types import RenderOutput, Rays, SceneEncoding, SourceViews

SCENE_BOX = SceneBox(center=(0.0, 0.0, 0.1), half_extent=0.3)
TABLE_HALF_SIZE = 0.3
TABLE_COLOUR = np.array([150, 150, 140], dtype=np.uint8)


@dataclass(frozen=True)
class Sphere:
    x: float
    y: float
    radius: float
    colour: tuple[int, int, int]
    lift: float = 0.0
    """Height of its lowest point above the table (0: resting on it)."""

    @property
    def center(self) -> np.ndarray:
        return np.array([self.x, self.y, self.radius + self.lift])


SEPARATED = (
    Sphere(-0.12, -0.08, 0.04, (200, 40, 40)),
    Sphere(0.10, -0.06, 0.035, (40, 200, 40)),
    Sphere(0.0, 0.12, 0.05, (40, 40, 200)),
)
# pressed together: the two surfaces meet along a circle, as faces of touching objects do
TOUCHING = (Sphere(-0.035, 0.0, 0.04, (200, 40, 40)), Sphere(0.035, 0.0, 0.04, (40, 200, 40)))


def ring_cameras(size: int = 96, count: int = 4, distance: float = 0.7, elevation_deg: float = 50.0) -> list[Camera]:
    focal = size / (2 * np.tan(np.radians(22.0)))
    K = np.array([[focal, 0, size / 2], [0, focal, size / 2], [0, 0, 1]])
    cameras = []
    for index in range(count):
        azimuth = 2 * np.pi * index / count + 0.3
        elevation = np.radians(elevation_deg)
        eye = distance * np.array([np.cos(azimuth) * np.cos(elevation), np.sin(azimuth) * np.cos(elevation), np.sin(elevation)])
        cameras.append(Camera(f"cam{index}", size, size, K, look_at(eye, np.array([0.0, 0.0, 0.03]))))
    return cameras


def cast(spheres, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (R,) along unit rays to the first surface (inf = none) and its id (0 table, k sphere, -1 none)."""
    distance = np.full(len(origins), np.inf)
    instance = np.full(len(origins), -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_table = -origins[:, 2] / directions[:, 2]
    hit_point = origins + directions * t_table[:, None]
    on_table = (t_table > 0) & np.all(np.abs(hit_point[:, :2]) <= TABLE_HALF_SIZE, axis=1)
    distance[on_table], instance[on_table] = t_table[on_table], 0
    for index, sphere in enumerate(spheres, start=1):
        offset = origins - sphere.center
        b = np.sum(offset * directions, axis=1)
        disc = b**2 - (np.sum(offset**2, axis=1) - sphere.radius**2)
        t = -b - np.sqrt(np.maximum(disc, 0.0))
        closer = (disc > 0) & (t > 0) & (t < distance)
        distance[closer], instance[closer] = t[closer], index
    return distance, instance


def render_frame(spheres, camera: Camera, stamp_ns: int = 0) -> tuple[CameraFrame, np.ndarray]:
    """A frame (flat colours, metric z-depth) and its ground-truth instance image (H, W)."""
    origins, directions = camera.pixel_rays()
    distance, instance = cast(spheres, origins, directions)
    palette = np.vstack([TABLE_COLOUR, [s.colour for s in spheres], [[0, 0, 0]]]).astype(np.uint8)
    image = palette[instance].reshape(camera.height, camera.width, 3)  # index -1 is the last row: black
    z = distance * (directions @ camera.cam_to_world[:3, 2])
    depth = np.where(np.isfinite(distance), z, np.nan).astype(np.float32).reshape(camera.height, camera.width)
    return CameraFrame(image, camera, stamp_ns, depth), instance.reshape(camera.height, camera.width)


def frame_set(spheres, cameras: list[Camera], sequence: int = 0, stamp_ns: int | None = None) -> tuple[FrameSet, dict[str, np.ndarray]]:
    stamp_ns = sequence * 100_000_000 if stamp_ns is None else stamp_ns
    frames, truth = {}, {}
    for camera in cameras:
        frames[camera.name], truth[camera.name] = render_frame(spheres, camera, stamp_ns)
    return FrameSet(frames, tuple(c.name for c in cameras), stamp_ns, sequence), truth


class KnownSceneModel(torch.nn.Module):
    """Test double for SlotLifter over the analytic scene (see the module docstring).

    slot_of_instance: instance id (0 table, 1.. spheres) -> slot index; set it to shuffle slots.
    """

    def __init__(self, spheres, num_slots: int = 8, scene_box: SceneBox = SCENE_BOX) -> None:
        super().__init__()
        self.anchor = torch.nn.Parameter(torch.zeros(1))  # so that callers can find the device
        self.config = PRESETS["tabletop-small"].model  # read for its options (an RGB encoder), not its sizes
        self.spheres = tuple(spheres)
        self.num_slots = num_slots
        self.scene_box = scene_box
        self.slot_of_instance = np.arange(len(self.spheres) + 1)
        self.encode_calls = 0
        self.last_init_slots: torch.Tensor | None = None

    def encode_scene(self, source: SourceViews, *, slot_noise: float = 0.0, init_slots=None) -> SceneEncoding:
        self.encode_calls += 1
        self.last_init_slots = init_slots
        slots = torch.randn(1, self.num_slots + 1, 4)  # the pipeline decodes one frame set at a time
        return SceneEncoding(slots, torch.zeros(1), torch.zeros(1), source)

    def with_points_per_ray(self, points_per_ray: int) -> "KnownSceneModel":
        return self  # the analytic field does not sample along rays

    def render_rays(self, encoding: SceneEncoding, rays: Rays, *, chunk_size=None, **_) -> RenderOutput:
        near, far = rays.near[0].double().numpy(), rays.far[0].double().numpy()
        # the first surface from each ray's near end on, as a field sampled over [near, far] sees it
        lead = np.where(np.isfinite(near), np.maximum(near, 0.0), 0.0)
        directions = rays.directions[0].double().numpy()
        starts = self.scene_box.points_to_world(rays.origins[0].double().numpy() + directions * lead[:, None])
        distance, instance = cast(self.spheres, starts, directions)
        distance = self.scene_box.distance_to_model(distance) + lead
        hit = (instance >= 0) & (distance >= near) & (distance <= far)
        probs = np.zeros((len(directions), self.num_slots))
        probs[:, 0] = 1.0
        probs[hit] = 0.0
        probs[hit, self.slot_of_instance[instance[hit]]] = 1.0
        depth = np.where(hit, distance, far)
        as_batch = lambda array: torch.as_tensor(array, dtype=torch.float32).unsqueeze(0)  # noqa: E731
        return RenderOutput(
            rgb=torch.zeros(1, len(directions), 3), depth=as_batch(depth), opacity=as_batch(hit.astype(np.float64)), slot_probs=as_batch(probs)
        )
