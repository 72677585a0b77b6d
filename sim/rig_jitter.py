"""Random camera placements per scene: rig randomisation (issue 9.1) and novel views.

A model trained on one fixed rig fails on the user's, so training scenes each get their own
variant of the rig: the whole rig turns by a random azimuth, every camera moves (azimuth and
elevation jitter, a fresh distance of 0.5-1.0 m), focal lengths change by up to +-20 %, principal
points shift, and the number of source cameras varies. Cameras beyond the rig's own count
copy a random rig camera's lens and fill the widest azimuth gap. Novel views (for evaluation)
are drawn on the upper hemisphere around the table.
"""

from __future__ import annotations

import numpy as np

from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import Rig
from slotlifter_sim.config import NovelViews, RigJitter
from slotlifter_sim.rigs import orbit_pose


def jitter_rig(rig: Rig, num_cameras: int, rng: np.random.Generator, jitter: RigJitter = RigJitter()) -> Rig:
    """A randomised variant of `rig` with `num_cameras` cameras, named cam0..cam{n-1}."""
    target = _workspace_target(rig)
    placements = [_orbit_angles(camera, target) for camera in rig.cameras]
    chosen = [int(i) for i in rng.permutation(len(rig.cameras))[: min(num_cameras, len(rig.cameras))]]
    templates = [rig.cameras[i] for i in chosen]
    azimuths = [placements[i][0] for i in chosen]
    elevations = [placements[i][1] for i in chosen]
    while len(templates) < num_cameras:
        azimuths.append(_widest_gap_middle(azimuths))
        elevations.append(float(rng.uniform(*jitter.elevation_range_deg)))
        templates.append(rig.cameras[int(rng.integers(len(rig.cameras)))])
    turn = float(rng.uniform(0.0, 360.0))
    cameras = []
    for index, (template, azimuth, elevation) in enumerate(zip(templates, azimuths, elevations)):
        azimuth = azimuth + turn + rng.uniform(-1, 1) * jitter.azimuth_jitter_deg
        elevation = float(np.clip(elevation + rng.uniform(-1, 1) * jitter.elevation_jitter_deg, *jitter.elevation_range_deg))
        aim = target + np.append(rng.uniform(-1, 1, size=2) * jitter.target_jitter, 0.0)
        pose = orbit_pose(azimuth, elevation, float(rng.uniform(*jitter.distance_range)), aim)
        cameras.append(Camera(f"cam{index}", template.width, template.height, _jittered_intrinsics(template, rng, jitter), pose, template.dist))
    return rig.with_cameras(tuple(cameras))


def novel_cameras(template: Camera, count: int, target: np.ndarray, rng: np.random.Generator, views: NovelViews = NovelViews()) -> tuple[Camera, ...]:
    """`count` cameras with `template`'s lens, named novel0.., looking at `target` from above."""
    cameras = []
    for index in range(count):
        pose = orbit_pose(float(rng.uniform(0, 360)), float(rng.uniform(*views.elevation_range_deg)), float(rng.uniform(*views.distance_range)), target)
        cameras.append(Camera(f"novel{index}", template.width, template.height, template.K, pose, template.dist))
    return tuple(cameras)


def _workspace_target(rig: Rig) -> np.ndarray:
    """The point the cameras aim at: the workspace centre, at table height."""
    target = (rig.workspace_min + rig.workspace_max) / 2
    target[2] = 0.0
    return target


def _orbit_angles(camera: Camera, target: np.ndarray) -> tuple[float, float]:
    """(azimuth, elevation) in degrees of a camera centre seen from `target`."""
    offset = camera.center - target
    azimuth = np.degrees(np.arctan2(offset[1], offset[0]))
    elevation = np.degrees(np.arctan2(offset[2], np.linalg.norm(offset[:2])))
    return float(azimuth), float(elevation)


def _widest_gap_middle(azimuths_deg: list[float]) -> float:
    ordered = np.sort(np.mod(azimuths_deg, 360.0))
    gaps = np.diff(np.append(ordered, ordered[0] + 360.0))
    widest = int(np.argmax(gaps))
    return float(ordered[widest] + gaps[widest] / 2)


def _jittered_intrinsics(camera: Camera, rng: np.random.Generator, jitter: RigJitter) -> np.ndarray:
    K = camera.K.copy()
    K[:2, :2] *= rng.uniform(1 - jitter.focal_scale, 1 + jitter.focal_scale)
    K[0, 2] += rng.uniform(-1, 1) * jitter.principal_shift * camera.width
    K[1, 2] += rng.uniform(-1, 1) * jitter.principal_shift * camera.height
    return K
