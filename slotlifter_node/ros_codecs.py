"""ROS sensor messages <-> numpy images and `Camera`s, without a ROS install.

The decoders take the plain objects `rosbags` deserialises from a bag. Those may come from ROS 2
(`k`, `d` in CameraInfo) or ROS 1 (`K`, `D`), so fields are looked up under both spellings, and
they cover the encodings robots record (`messages.decode_image` covers only the node's own
outputs). The few builders here complement `messages.py` (CompressedImage, TransformStamped)
and make ROS 2 messages with its typestore; a ROS 1 writer serialises them with
`serialize_ros1`, which adds the header's `seq`.

Conventions: images come out as (H, W, 3) uint8 RGB like `CameraFrame.image`; depth as (H, W)
float32 metres with NaN for "no measurement" (REP 118: 16UC1 is millimetres, 0 = none; 32FC1 is
metres). Camera frames in tf are optical frames (REP 103, the project's OpenCV convention), the
frame named by the CameraInfo header, so no axis flip is needed here.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.conventions import intrinsics_from_opencv


class RosDecodeError(ValueError):
    """A message that cannot be turned into an image, a camera or a pose; says which and why."""


# encoding -> (numpy dtype, channels); the colour conversion is applied afterwards
_RAW_LAYOUTS = {
    "rgb8": (np.uint8, 3), "bgr8": (np.uint8, 3), "rgba8": (np.uint8, 4), "bgra8": (np.uint8, 4),
    "rgb16": (np.uint16, 3), "bgr16": (np.uint16, 3), "rgba16": (np.uint16, 4), "bgra16": (np.uint16, 4),
    "mono8": (np.uint8, 1), "8UC1": (np.uint8, 1), "mono16": (np.uint16, 1),
    "8UC3": (np.uint8, 3),
    "bayer_rggb8": (np.uint8, 1), "bayer_bggr8": (np.uint8, 1), "bayer_gbrg8": (np.uint8, 1), "bayer_grbg8": (np.uint8, 1),
    "yuv422": (np.uint8, 2), "uyvy": (np.uint8, 2), "yuv422_yuy2": (np.uint8, 2), "yuyv": (np.uint8, 2),
    "16UC1": (np.uint16, 1), "32FC1": (np.float32, 1),
}
COLOR_ENCODINGS = tuple(name for name in _RAW_LAYOUTS if name not in ("16UC1", "32FC1"))
DEPTH_ENCODINGS = ("16UC1", "32FC1")


def _field(msg, name: str):
    """A field under its ROS 2 (lower-case) or ROS 1 (upper-case) name."""
    if hasattr(msg, name):
        return getattr(msg, name)
    return getattr(msg, name.upper())


# --- images -----------------------------------------------------------------------------------


def _raw_pixels(msg, where: str) -> np.ndarray:
    """sensor_msgs/Image -> (H, W, C) array of the encoding's dtype, row padding removed."""
    encoding = str(msg.encoding)
    if encoding not in _RAW_LAYOUTS:
        raise RosDecodeError(f"{where}: unsupported image encoding {encoding!r} (supported: {', '.join(_RAW_LAYOUTS)})")
    dtype, channels = _RAW_LAYOUTS[encoding]
    dtype = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    row_bytes = width * channels * dtype.itemsize
    data = np.asarray(msg.data, dtype=np.uint8)
    if height == 0 or width == 0:
        raise RosDecodeError(f"{where}: empty image ({width}x{height})")
    if step < row_bytes or data.size < step * height:
        raise RosDecodeError(
            f"{where}: {encoding} image {width}x{height} needs {row_bytes} bytes per row and "
            f"{step * height} in all, got step {step} and {data.size} bytes"
        )
    rows = data[: step * height].reshape(height, step)[:, :row_bytes]
    return np.ascontiguousarray(rows).view(dtype).reshape(height, width, channels).astype(dtype.newbyteorder("="))


def image_to_rgb(msg, where: str) -> np.ndarray:
    """sensor_msgs/Image (any colour, mono, Bayer or YUV encoding) -> (H, W, 3) uint8 RGB."""
    import cv2

    encoding = str(msg.encoding)
    if encoding in DEPTH_ENCODINGS:
        raise RosDecodeError(f"{where}: {encoding} is a depth encoding, not a colour image")
    pixels = _raw_pixels(msg, where)
    if pixels.dtype == np.uint16:
        pixels = (pixels >> 8).astype(np.uint8)
    if encoding.startswith("bayer_"):
        # OpenCV names a Bayer pattern by its second row, ROS by its first (as cv_bridge maps it)
        code = {"rggb": cv2.COLOR_BayerBG2RGB, "bggr": cv2.COLOR_BayerRG2RGB,
                "gbrg": cv2.COLOR_BayerGR2RGB, "grbg": cv2.COLOR_BayerGB2RGB}[encoding[6:10]]
        return cv2.cvtColor(pixels[..., 0], code)
    if encoding in ("yuv422", "uyvy"):
        return cv2.cvtColor(pixels, cv2.COLOR_YUV2RGB_UYVY)
    if encoding in ("yuv422_yuy2", "yuyv"):
        return cv2.cvtColor(pixels, cv2.COLOR_YUV2RGB_YUY2)
    if pixels.shape[2] == 1:
        return np.repeat(pixels, 3, axis=2)
    if encoding.startswith("bgr") or encoding == "8UC3":
        pixels = pixels[..., 2::-1]
    return np.ascontiguousarray(pixels[..., :3])


def image_to_depth(msg, where: str) -> np.ndarray:
    """sensor_msgs/Image 16UC1 (mm) or 32FC1 (m) -> (H, W) float32 metres, NaN where none."""
    if str(msg.encoding) not in DEPTH_ENCODINGS:
        raise RosDecodeError(f"{where}: depth image must be 16UC1 or 32FC1, got {msg.encoding!r}")
    pixels = _raw_pixels(msg, where)[..., 0]
    if pixels.dtype == np.uint16:
        depth = pixels.astype(np.float32) / 1000.0
        depth[pixels == 0] = np.nan
        return depth
    depth = pixels.astype(np.float32)
    depth[~np.isfinite(depth) | (depth <= 0)] = np.nan
    return depth


def compressed_to_rgb(msg, where: str) -> np.ndarray:
    """sensor_msgs/CompressedImage (jpeg or png) -> (H, W, 3) uint8 RGB."""
    import cv2

    data = np.asarray(msg.data, dtype=np.uint8)
    decoded = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if decoded is None:
        raise RosDecodeError(f"{where}: could not decode the {msg.format!r} compressed image ({data.size} bytes)")
    return cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB)


def rgb_to_compressed(rgb: np.ndarray, stamp_ns: int, frame_id: str, image_format: str = "jpeg"):
    """(H, W, 3) uint8 RGB -> sensor_msgs/CompressedImage, `image_format` "jpeg" or "png"."""
    import cv2

    from slotlifter_node import messages

    ok, encoded = cv2.imencode(".jpg" if image_format == "jpeg" else ".png", np.ascontiguousarray(rgb[..., ::-1]))
    if not ok:
        raise ValueError(f"cv2 could not encode a {rgb.shape} image as {image_format}")
    return messages.new_message(
        "sensor_msgs/msg/CompressedImage", header=messages.header(stamp_ns, frame_id), format=image_format, data=encoded.reshape(-1),
    )


# --- calibration --------------------------------------------------------------------------------

# distortion models that are OpenCV's pinhole model with that many coefficients
_DISTORTION_MODELS = {"plumb_bob": (4, 5), "rational_polynomial": (8, 12, 14)}


def camera_info_to_camera(msg, name: str, cam_to_world: np.ndarray, where: str) -> Camera:
    """sensor_msgs/CameraInfo + the optical frame's pose (4, 4) -> Camera."""
    K = intrinsics_from_opencv(np.asarray(_field(msg, "k"), dtype=np.float64).reshape(3, 3))
    dist = np.asarray(_field(msg, "d"), dtype=np.float64).reshape(-1)
    model = str(msg.distortion_model)
    if dist.size and np.any(dist != 0) and dist.size not in _DISTORTION_MODELS.get(model, ()):
        raise RosDecodeError(
            f"{where}: distortion_model {model!r} with {dist.size} coefficients is not OpenCV's pinhole model "
            f"(supported: plumb_bob, rational_polynomial)"
        )
    if K[0, 0] <= 0 or K[1, 1] <= 0 or K[2, 2] != 1:
        raise RosDecodeError(f"{where}: camera_info K is not a valid intrinsic matrix: {K.reshape(-1).tolist()}")
    try:
        return Camera(name, int(msg.width), int(msg.height), K, cam_to_world, dist)
    except ValueError as error:
        raise RosDecodeError(f"{where}: {error}") from None


# --- transforms ---------------------------------------------------------------------------------


def transform_to_matrix(transform) -> np.ndarray:
    """geometry_msgs/Transform -> (4, 4) parent <- child."""
    from scipy.spatial.transform import Rotation

    q, t = transform.rotation, transform.translation
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    matrix[:3, 3] = (t.x, t.y, t.z)
    return matrix


def matrix_to_transform_stamped(pose: np.ndarray, parent: str, child: str, stamp_ns: int):
    """(4, 4) parent <- child -> geometry_msgs/TransformStamped."""
    from scipy.spatial.transform import Rotation

    from slotlifter_node.messages import header, new_message

    x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
    translation = new_message("geometry_msgs/msg/Vector3", x=float(pose[0, 3]), y=float(pose[1, 3]), z=float(pose[2, 3]))
    rotation = new_message("geometry_msgs/msg/Quaternion", x=float(x), y=float(y), z=float(z), w=float(w))
    transform = new_message("geometry_msgs/msg/Transform", translation=translation, rotation=rotation)
    return new_message("geometry_msgs/msg/TransformStamped", header=header(stamp_ns, parent), child_frame_id=child, transform=transform)


def resolve_frames(transforms: Iterable, world_frame: str) -> dict[str, np.ndarray]:
    """TransformStamped messages (e.g. all of /tf_static) -> frame name -> (4, 4) world <- frame.

    Frames not connected to `world_frame` are left out; the caller names the one it misses.
    """
    parent_of = {str(t.child_frame_id).lstrip("/"): (str(t.header.frame_id).lstrip("/"), transform_to_matrix(t.transform)) for t in transforms}
    poses = {world_frame: np.eye(4)}

    def pose_of(frame: str, visiting: tuple[str, ...] = ()) -> np.ndarray | None:
        if frame in poses:
            return poses[frame]
        if frame not in parent_of or frame in visiting:
            return None
        parent, parent_to_frame = parent_of[frame]
        parent_pose = pose_of(parent, visiting + (frame,))
        if parent_pose is None:
            return None
        poses[frame] = parent_pose @ parent_to_frame
        return poses[frame]

    for frame in parent_of:
        pose_of(frame)
    return poses
