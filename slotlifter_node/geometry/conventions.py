"""Every axis flip of the project, each with its inverse (tests check the round trips).

Frames involved:
    OpenCV optical (the project's convention, = ROS optical frame): x right, y down, z forward.
    OpenGL camera (uORF, Blender, NeRF code): x right, y up, z backward (the camera looks along -z).
    ROS body frame (REP 103, e.g. `camera_link`): x forward, y left, z up.
All poses are 4x4 `*_to_world` transforms; a flip changes the camera's axes, never its centre.
"""

from __future__ import annotations

import numpy as np

# OpenCV optical axes expressed in OpenGL camera axes (y and z flip sign; its own inverse).
OPENCV_TO_OPENGL = np.diag([1.0, -1.0, -1.0, 1.0])

# Columns: the optical x (right), y (down), z (forward) axes written in the body frame.
OPTICAL_TO_BODY = np.array(
    [
        [0.0, 0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0, 0.0],
        [0.0, -1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
)


def opencv_to_opengl_pose(cam_to_world: np.ndarray) -> np.ndarray:
    """[..., 4, 4] OpenCV-camera cam_to_world -> the same camera as an OpenGL cam_to_world."""
    return np.asarray(cam_to_world, dtype=np.float64) @ OPENCV_TO_OPENGL


def opengl_to_opencv_pose(cam_to_world: np.ndarray) -> np.ndarray:
    """[..., 4, 4] OpenGL-camera cam_to_world -> OpenCV cam_to_world."""
    return np.asarray(cam_to_world, dtype=np.float64) @ OPENCV_TO_OPENGL


def optical_pose_from_body(body_to_world: np.ndarray) -> np.ndarray:
    """[..., 4, 4] pose of a ROS body frame (x forward) -> pose of its optical frame (z forward)."""
    return np.asarray(body_to_world, dtype=np.float64) @ OPTICAL_TO_BODY


def body_pose_from_optical(optical_to_world: np.ndarray) -> np.ndarray:
    """[..., 4, 4] pose of an optical frame -> pose of the matching ROS body frame."""
    return np.asarray(optical_to_world, dtype=np.float64) @ OPTICAL_TO_BODY.T


# OpenCV, ROS CameraInfo and depthai put the centre of pixel (0, 0) at (0, 0); this project puts
# it at (0.5, 0.5), so a pixel covers [u, u + 1). The principal point differs by this offset.
OPENCV_TO_PROJECT_PIXELS = 0.5


def intrinsics_from_opencv(K_opencv: np.ndarray) -> np.ndarray:
    """(3, 3) K in OpenCV's pixel convention (ROS CameraInfo, cv2.calibrateCamera) -> ours."""
    K = np.array(K_opencv, dtype=np.float64)
    K[:2, 2] += OPENCV_TO_PROJECT_PIXELS
    return K


def intrinsics_to_opencv(K_project: np.ndarray) -> np.ndarray:
    """(3, 3) K in this project's pixel convention -> OpenCV's (for CameraInfo, cv2 calls)."""
    K = np.array(K_project, dtype=np.float64)
    K[:2, 2] -= OPENCV_TO_PROJECT_PIXELS
    return K
