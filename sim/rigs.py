"""The simulated rigs' calibration files, written by code so their geometry is stated once.

`python -m slotlifter_sim.rigs` rewrites calibration/rigs/sim-*.yaml. The cameras have a real
camera's native size (512 x 512, square so that `--size S` gives S x S images) and look at a
point just above the table centre; the world frame is the table frame (z up, top at z = 0).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slotlifter_node.geometry.camera import Camera, look_at
from slotlifter_node.geometry.rig import Rig, save_rig

NATIVE_SIZE = 512
FOCAL_PX = 650.0  # about 43 degrees horizontal field of view at 512 px
LOOK_AT = np.array([0.0, 0.0, 0.03])
WORKSPACE_MIN = np.array([-0.3, -0.3, -0.02])
WORKSPACE_MAX = np.array([0.3, 0.3, 0.25])
RIG_DIR = Path(__file__).resolve().parent.parent / "calibration" / "rigs"


def orbit_pose(azimuth_deg: float, elevation_deg: float, distance: float, target: np.ndarray = LOOK_AT) -> np.ndarray:
    """(4, 4) cam_to_world of a camera on a sphere around `target`, looking at it."""
    azimuth, elevation = np.radians(azimuth_deg), np.radians(elevation_deg)
    offset = distance * np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    return look_at(target + offset, target)


def native_intrinsics(focal_px: float = FOCAL_PX, size: int = NATIVE_SIZE) -> np.ndarray:
    return np.array([[focal_px, 0.0, size / 2], [0.0, focal_px, size / 2], [0.0, 0.0, 1.0]])


def orbit_rig(name: str, placements: list[tuple[float, float, float]]) -> Rig:
    """A rig of cameras at (azimuth deg, elevation deg, distance m), all looking at the table."""
    cameras = tuple(
        Camera(f"cam{index}", NATIVE_SIZE, NATIVE_SIZE, native_intrinsics(), orbit_pose(*placement), dist=np.zeros(5))
        for index, placement in enumerate(placements)
    )
    return Rig(name, "world", cameras, np.eye(4), WORKSPACE_MIN.copy(), WORKSPACE_MAX.copy())


def tabletop_4cam() -> Rig:
    """Four cameras around the table, 0.6 to 0.9 m away, 35 to 55 degrees up (the training rig)."""
    return orbit_rig("sim-tabletop-4cam", [(45.0, 40.0, 0.7), (135.0, 50.0, 0.6), (225.0, 35.0, 0.9), (315.0, 55.0, 0.75)])


def tabletop_8cam_ring() -> Rig:
    """Eight cameras on a ring 0.75 m from the table centre, elevations alternating 35/50 deg."""
    return orbit_rig("sim-tabletop-8cam-ring", [(22.5 + 45.0 * i, 35.0 if i % 2 == 0 else 50.0, 0.75) for i in range(8)])


def tabletop_3cam() -> Rig:
    """The training rig less its last camera: an unseen rig for `slotlifter eval --rig` (issue 9)."""
    rig = tabletop_4cam().subset(["cam0", "cam1", "cam2"])
    return Rig("sim-tabletop-3cam", rig.frame_id, rig.cameras, rig.rig_to_world, rig.workspace_min, rig.workspace_max)


def write_rig_files(directory: Path = RIG_DIR) -> list[Path]:
    paths = []
    for rig in (tabletop_4cam(), tabletop_8cam_ring(), tabletop_3cam()):
        path = directory / f"{rig.name}.yaml"
        save_rig(rig, path, header=f"{rig.name}: simulated rig, written by `python -m slotlifter_sim.rigs`.\nFormat: see slotlifter_node/geometry/rig.py.")
        paths.append(path)
    return paths


if __name__ == "__main__":
    for written in write_rig_files():
        print(f"wrote {written}")
