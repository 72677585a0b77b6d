"""Checking a frame set and turning its images into the pinhole views the model was trained on.

The model knows neither lens distortion nor the camera's native size: every image is remapped
to an undistorted pinhole camera of the model's input size, with the same pose and the
intrinsics scaled to match (`Camera.resized`). Anything the pipeline cannot decode raises
`PerceptionInputError`, which names the frame set, the camera and the field, so that the node
can log it and carry on with the next frame set.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from slotlifter_node.frames import CameraFrame, FrameSet
from slotlifter_node.geometry.camera import Camera


class PerceptionInputError(ValueError):
    """A frame set the pipeline cannot decode; the message says what is wrong and where."""


@dataclass(frozen=True, eq=False)
class PreparedView:
    """One present camera, ready for the model.

    native: the camera at the size its image was delivered in (distortion kept); masks are
        produced at this size.
    pinhole: the same camera undistorted at the model's input size.
    image: (H, W, 3) uint8 RGB seen by `pinhole`.
    native_image: the frame's image as delivered, uint8 RGB seen by `native`.
    """

    name: str
    native: Camera
    pinhole: Camera
    image: np.ndarray
    native_image: np.ndarray


def validate_frame_set(frame_set: FrameSet, max_views: int | None) -> None:
    """Raise `PerceptionInputError` unless every frame is a finite RGB image with a finite pose."""
    where = f"frame set {frame_set.sequence}"
    if not frame_set.frames:
        raise PerceptionInputError(f"{where}: no camera frames (expected {', '.join(frame_set.expected_cameras) or 'some'})")
    if max_views is not None and len(frame_set.frames) > max_views:
        raise PerceptionInputError(
            f"{where}: {len(frame_set.frames)} cameras ({', '.join(frame_set.frames)}) but the checkpoint "
            f"supports at most {max_views} source view(s)"
        )
    for name, frame in frame_set.frames.items():
        _validate_frame(f"{where}, camera {name!r}", frame)


def _validate_frame(where: str, frame: CameraFrame) -> None:
    image = np.asarray(frame.image)
    if image.ndim != 3 or image.shape[2] != 3:
        raise PerceptionInputError(f"{where}: image has shape {image.shape}, the model needs (H, W, 3) RGB")
    if min(image.shape[:2]) == 0:
        raise PerceptionInputError(f"{where}: image is empty, shape {image.shape}")
    if image.dtype != np.uint8:
        if not np.issubdtype(image.dtype, np.floating):
            raise PerceptionInputError(f"{where}: image dtype {image.dtype}, expected uint8 (or float in [0, 1])")
        if not np.all(np.isfinite(image)):
            raise PerceptionInputError(f"{where}: image contains NaN or infinite pixels")
    for field_name in ("K", "cam_to_world", "dist"):
        if not np.all(np.isfinite(getattr(frame.camera, field_name))):
            raise PerceptionInputError(f"{where}: camera {field_name} contains NaN or infinite values")
    if frame.depth is not None:
        _validate_depth(where, np.asarray(frame.depth))


def _validate_depth(where: str, depth: np.ndarray) -> None:
    """NaN and 0 mean "no measurement"; anything else must be a finite positive distance."""
    if depth.ndim != 2 or min(depth.shape) == 0:
        raise PerceptionInputError(f"{where}: depth has shape {depth.shape}, expected a non-empty (H, W) z-depth image")
    if not np.issubdtype(depth.dtype, np.floating):
        raise PerceptionInputError(f"{where}: depth dtype {depth.dtype}, expected float metres (NaN = no measurement)")
    measured = depth[~np.isnan(depth)]
    if np.isinf(measured).any() or (measured < 0).any():
        raise PerceptionInputError(f"{where}: depth contains infinite or negative values (use NaN for no measurement)")


def prepare_view(name: str, frame: CameraFrame, height: int, width: int) -> PreparedView:
    """The frame as the model's pinhole input view of size (height, width)."""
    image = _as_uint8(frame.image)
    image_height, image_width = image.shape[:2]
    native = frame.camera
    if (native.height, native.width) != (image_height, image_width):
        native = native.resized(image_width, image_height)
    pinhole = Camera(name, width, height, native.resized(width, height).K, native.cam_to_world)
    return PreparedView(name, native, pinhole, _to_pinhole(image, native, pinhole), image)


def native_to_pinhole_pixels(native: Camera, pinhole: Camera) -> np.ndarray:
    """(H_native, W_native, 2) position in `pinhole` pixels of every native pixel centre.

    Both cameras share a pose, so a native pixel's (undistorted) ray projects straight into the
    pinhole image; without distortion this is just the scale between the two sizes.
    """
    origins, directions = native.pixel_rays()
    pixels, _ = pinhole.project(origins + directions)
    return pixels.reshape(native.height, native.width, 2)


def _to_pinhole(image: np.ndarray, native: Camera, pinhole: Camera) -> np.ndarray:
    if not native.has_distortion:
        # area averaging, because a plain remap aliases when shrinking a 640x480 image to 64x64
        interpolation = cv2.INTER_AREA if pinhole.width < native.width else cv2.INTER_LINEAR
        return cv2.resize(image, (pinhole.width, pinhole.height), interpolation=interpolation)
    origins, directions = pinhole.pixel_rays()
    source_pixels, _ = native.project(origins + directions)
    maps = (source_pixels - 0.5).reshape(pinhole.height, pinhole.width, 2).astype(np.float32)  # cv2 indexes pixel centres at integers
    return cv2.remap(image, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _as_uint8(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.dtype == np.uint8:
        return np.ascontiguousarray(image)
    return np.round(np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8)
