"""Pinhole cameras in the one convention this project uses.

Convention (OpenCV, which is also the ROS optical frame, REP 103): x right, y down, z forward;
`cam_to_world` is a 4x4 rigid transform from the camera's optical frame to the world (rig) frame;
`K` is in pixels and pixel centres sit at +0.5 (pixel (0, 0) covers [0, 1) x [0, 1)); metres.
Lens distortion follows OpenCV's model (k1, k2, p1, p2[, k3[, k4, k5, k6]]).

This module is numpy-only; its torch twin for batched model maths is `geometry.rays`.
Every axis flip in the project lives in `geometry.conventions`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _as_matrix(value, shape: tuple[int, ...], what: str) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape:
        raise ValueError(f"{what}: expected shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what}: contains NaN or infinite values")
    return array


@dataclass(frozen=True, eq=False)
class Camera:
    """One calibrated camera.

    name: the camera's name in the rig file (also its ROS frame suffix).
    width, height: image size in pixels.
    K: (3, 3) intrinsics in pixels.
    cam_to_world: (4, 4) pose of the optical frame in the world frame.
    dist: OpenCV distortion coefficients, length 0, 4, 5 or 8 (empty = none).
    """

    name: str
    width: int
    height: int
    K: np.ndarray
    cam_to_world: np.ndarray
    dist: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise ValueError(f"camera {self.name!r}: image size must be positive, got {self.width}x{self.height}")
        object.__setattr__(self, "K", _as_matrix(self.K, (3, 3), f"camera {self.name!r} K"))
        object.__setattr__(self, "cam_to_world", _as_matrix(self.cam_to_world, (4, 4), f"camera {self.name!r} cam_to_world"))
        dist = np.asarray(self.dist, dtype=np.float64).reshape(-1)
        if dist.size not in (0, 4, 5, 8, 12, 14):
            raise ValueError(f"camera {self.name!r} dist: OpenCV wants 4, 5, 8, 12 or 14 coefficients, got {dist.size}")
        object.__setattr__(self, "dist", dist)

    @property
    def has_distortion(self) -> bool:
        return bool(self.dist.size and np.any(self.dist != 0))

    @property
    def center(self) -> np.ndarray:
        """(3,) camera centre in the world frame."""
        return self.cam_to_world[:3, 3].copy()

    @property
    def world_to_cam(self) -> np.ndarray:
        """(4, 4) inverse of cam_to_world (rigid, so computed exactly)."""
        rotation = self.cam_to_world[:3, :3]
        inverse = np.eye(4)
        inverse[:3, :3] = rotation.T
        inverse[:3, 3] = -rotation.T @ self.cam_to_world[:3, 3]
        return inverse

    def project(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) -> pixel coordinates (N, 2) and z-depth (N,), distortion applied."""
        points = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        cam = points @ self.world_to_cam[:3, :3].T + self.world_to_cam[:3, 3]
        z = cam[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = cam[:, :2] / z[:, None]
        if self.has_distortion:
            xy = _distort(xy, self.dist)
        pixels = xy @ self.K[:2, :2].T + self.K[:2, 2]
        return pixels, z

    def pixel_rays(self, pixels: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Rays through pixel positions.

        pixels: (N, 2) continuous pixel coordinates; default every pixel centre, row-major.
        Returns origins (N, 3) and unit directions (N, 3) in the world frame; distortion undone.
        """
        if pixels is None:
            pixels = pixel_centers(self.width, self.height).reshape(-1, 2)
        pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        xy = (pixels - self.K[:2, 2]) @ np.linalg.inv(self.K[:2, :2]).T
        if self.has_distortion:
            xy = _undistort(xy, self.dist)
        directions_cam = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
        directions = directions_cam @ self.cam_to_world[:3, :3].T
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        origins = np.broadcast_to(self.center, directions.shape).copy()
        return origins, directions

    def resized(self, width: int, height: int) -> "Camera":
        """The same camera seen at another image size: K scaled so pixel centres keep their rays."""
        sx, sy = width / self.width, height / self.height
        K = self.K.copy()
        K[0] *= sx
        K[1] *= sy
        return Camera(self.name, int(width), int(height), K, self.cam_to_world, self.dist)

    def with_pose(self, cam_to_world: np.ndarray) -> "Camera":
        return Camera(self.name, self.width, self.height, self.K, cam_to_world, self.dist)


def pixel_centers(width: int, height: int) -> np.ndarray:
    """(H, W, 2) pixel-centre coordinates (u, v) = (col + 0.5, row + 0.5)."""
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    return np.stack([u, v], axis=-1)


def _distort(xy: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Normalised image coordinates (N, 2) -> distorted ones, OpenCV's radial-tangential model."""
    import cv2

    points = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    projected, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), np.eye(3), dist)
    return projected.reshape(-1, 2)


def _undistort(xy: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Distorted normalised coordinates (N, 2) -> undistorted ones (OpenCV's iterative inverse)."""
    import cv2

    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
    # OpenCV 5 folded undistortPointsIter into undistortPoints (criteria after dst, R, P)
    undistorted = cv2.undistortPoints(xy.reshape(-1, 1, 2), np.eye(3), dist, None, None, None, criteria)
    return undistorted.reshape(-1, 2)


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """(4, 4) cam_to_world for an optical frame at `eye` looking at `target` (world z up)."""
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:
        raise ValueError("look_at: view direction is parallel to the up vector")
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, down, forward, eye
    return pose
