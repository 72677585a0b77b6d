"""Rig files: the calibration of a multi-camera rig, the same YAML for real and simulated rigs.

File layout (all lengths in metres, poses are rigid transforms)::

    name: sim-tabletop-4cam
    frame_id: world                  # name of the world frame the rig is placed in
    pose_in_world:                   # rig frame -> world frame
      rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]      # 3x3 matrix, rows; no quaternions
      translation: [0, 0, 0]
    workspace:                       # axis-aligned bounds in the world frame; they define the
      min: [-0.3, -0.3, -0.02]       # model's normalisation (`Rig.scene_box`), nowhere else
      max: [0.3, 0.3, 0.25]
    cameras:
      - name: cam0
        width: 512
        height: 512
        K: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]      # pixels, pixel centres at +0.5
        dist: [k1, k2, p1, p2, k3]   # OpenCV model; 0, 4, 5, 8, 12 or 14 values ([] = none)
        pose_in_rig:                 # OpenCV optical frame (x right, y down, z forward) -> rig
          rotation: [[...], [...], [...]]   # columns are the optical axes in the rig frame
          translation: [x, y, z]

Rotations must be orthonormal with determinant +1 to 1e-4 (rounding of a hand-written file is
projected onto the nearest rotation). Any missing, NaN or ill-formed field raises `RigFileError`
naming the file, the camera and the field.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import yaml

from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.scene_box import SceneBox

ROTATION_TOLERANCE = 1e-4


class RigFileError(ValueError):
    """A rig file is missing or wrong; the message names the file, the camera and the field."""


@dataclass(frozen=True, eq=False)
class Rig:
    """A calibrated rig placed in the world.

    cameras: camera poses are cam_to_world = rig_to_world @ cam_to_rig.
    rig_to_world: (4, 4) pose of the rig frame in the world frame `frame_id`.
    workspace_min, workspace_max: (3,) world-frame bounds of the space the objects are in.
    """

    name: str
    frame_id: str
    cameras: tuple[Camera, ...]
    rig_to_world: np.ndarray
    workspace_min: np.ndarray
    workspace_max: np.ndarray

    @property
    def camera_names(self) -> tuple[str, ...]:
        return tuple(camera.name for camera in self.cameras)

    @property
    def scene_box(self) -> SceneBox:
        """The model normalisation: the workspace's centre, and its largest half-size as 1 unit."""
        center = (self.workspace_min + self.workspace_max) / 2
        half_extent = float(np.max(self.workspace_max - self.workspace_min) / 2)
        return SceneBox(center=tuple(float(c) for c in center), half_extent=half_extent)

    def camera(self, name: str) -> Camera:
        for camera in self.cameras:
            if camera.name == name:
                return camera
        raise KeyError(f"rig {self.name!r} has no camera {name!r}; it has {list(self.camera_names)}")

    def subset(self, names: list[str] | tuple[str, ...]) -> "Rig":
        """The same rig with only the named cameras, in the given order."""
        return replace(self, cameras=tuple(self.camera(name) for name in names))

    def with_cameras(self, cameras: tuple[Camera, ...]) -> "Rig":
        return replace(self, cameras=tuple(cameras))

    def height_for_width(self, width: int) -> int:
        """The image height that keeps the first camera's aspect ratio at `width` pixels."""
        return round(width * self.cameras[0].height / self.cameras[0].width)

    def resized(self, width: int, height: int) -> "Rig":
        """Every camera at another image size (K rescaled, see `Camera.resized`)."""
        return self.with_cameras(tuple(camera.resized(width, height) for camera in self.cameras))


def load_rig(path: str | Path) -> Rig:
    path = Path(path)
    if not path.is_file():
        raise RigFileError(f"{path}: rig file not found")
    try:
        content = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise RigFileError(f"{path}: not valid YAML ({error})") from None
    top = _Reader(content, f"{path}")
    rig_to_world = _pose(top.mapping("pose_in_world"), f"{path}: pose_in_world")
    workspace = _Reader(top.mapping("workspace"), f"{path}: workspace")
    workspace_min, workspace_max = workspace.array("min", (3,)), workspace.array("max", (3,))
    if not np.all(workspace_max > workspace_min):
        raise RigFileError(f"{path}: workspace: field 'max' must exceed 'min' on every axis")
    entries = top.value("cameras", list)
    if not entries:
        raise RigFileError(f"{path}: field 'cameras' is empty")
    cameras = tuple(_camera(entry, rig_to_world, f"{path}: camera {_camera_label(entry, index)}") for index, entry in enumerate(entries))
    names = [camera.name for camera in cameras]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise RigFileError(f"{path}: camera names must be unique, repeated: {duplicates}")
    return Rig(
        name=top.value("name", str),
        frame_id=top.value("frame_id", str),
        cameras=cameras,
        rig_to_world=rig_to_world,
        workspace_min=workspace_min,
        workspace_max=workspace_max,
    )


def save_rig(rig: Rig, path: str | Path, header: str = "") -> None:
    """Write a rig file that `load_rig` reads back to the same rig. header: comment lines on top."""
    world_to_rig = np.linalg.inv(rig.rig_to_world)
    content = {
        "name": rig.name,
        "frame_id": rig.frame_id,
        "pose_in_world": _pose_to_dict(rig.rig_to_world),
        "workspace": {"min": rig.workspace_min.tolist(), "max": rig.workspace_max.tolist()},
        "cameras": [
            {
                "name": camera.name,
                "width": int(camera.width),
                "height": int(camera.height),
                "K": camera.K.tolist(),
                "dist": camera.dist.tolist(),
                "pose_in_rig": _pose_to_dict(world_to_rig @ camera.cam_to_world),
            }
            for camera in rig.cameras
        ],
    }
    comments = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    Path(path).write_text(comments + yaml.safe_dump(content, sort_keys=False, default_flow_style=None, width=1000))


def _camera_label(entry, index: int) -> str:
    name = entry.get("name") if isinstance(entry, dict) else None
    return repr(name) if isinstance(name, str) else f"#{index}"


def _camera(entry, rig_to_world: np.ndarray, where: str) -> Camera:
    fields = _Reader(entry, where)
    name = fields.value("name", str)
    width, height = fields.value("width", int), fields.value("height", int)
    for field, size in (("width", width), ("height", height)):
        if size <= 0:
            raise RigFileError(f"{where}: field {field!r} must be a positive image size, got {size}")
    K = fields.array("K", (3, 3))
    if not (K[0, 0] > 0 and K[1, 1] > 0 and np.allclose(K[2], [0, 0, 1])):
        raise RigFileError(f"{where}: field 'K' needs positive focal lengths and a last row [0, 0, 1]")
    dist = fields.array("dist", None).reshape(-1)
    if dist.size not in (0, 4, 5, 8, 12, 14):
        raise RigFileError(f"{where}: field 'dist' needs 0, 4, 5, 8, 12 or 14 OpenCV coefficients, got {dist.size}")
    cam_to_rig = _pose(fields.mapping("pose_in_rig"), f"{where}: pose_in_rig")
    return Camera(name=name, width=width, height=height, K=K, cam_to_world=rig_to_world @ cam_to_rig, dist=dist)


def _pose(entry: dict, where: str) -> np.ndarray:
    fields = _Reader(entry, where)
    rotation = fields.array("rotation", (3, 3))
    error = np.abs(rotation.T @ rotation - np.eye(3)).max()
    if error > ROTATION_TOLERANCE or np.linalg.det(rotation) < 0:
        raise RigFileError(f"{where}: field 'rotation' is not a rotation (|R^T R - I| = {error:.2g}, det = {np.linalg.det(rotation):.3f})")
    u, _, vt = np.linalg.svd(rotation)
    pose = np.eye(4)
    pose[:3, :3] = u @ vt
    pose[:3, 3] = fields.array("translation", (3,))
    return pose


def _pose_to_dict(pose: np.ndarray) -> dict:
    return {"rotation": pose[:3, :3].tolist(), "translation": pose[:3, 3].tolist()}


class _Reader:
    """Required fields of one YAML mapping, failing with the file/camera/field in the message."""

    def __init__(self, content, where: str) -> None:
        if not isinstance(content, dict):
            raise RigFileError(f"{where}: expected a mapping, got {type(content).__name__}")
        self.content = content
        self.where = where

    def value(self, name: str, kind: type):
        if name not in self.content or self.content[name] is None:
            raise RigFileError(f"{self.where}: missing field {name!r}")
        value = self.content[name]
        if isinstance(value, bool) or not isinstance(value, kind):
            raise RigFileError(f"{self.where}: field {name!r} should be a {kind.__name__}, got {value!r}")
        return value

    def mapping(self, name: str) -> dict:
        return self.value(name, dict)

    def array(self, name: str, shape: tuple[int, ...] | None) -> np.ndarray:
        value = self.value(name, list)
        try:
            array = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise RigFileError(f"{self.where}: field {name!r} is not a numeric array: {value!r}") from None
        if shape is not None and array.shape != shape:
            raise RigFileError(f"{self.where}: field {name!r} should have shape {shape}, got {array.shape}")
        if not np.all(np.isfinite(array)):
            raise RigFileError(f"{self.where}: field {name!r} contains NaN or infinite values")
        return array
