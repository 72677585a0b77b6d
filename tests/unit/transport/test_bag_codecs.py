"""ROS image / calibration / tf decoding as replay reads it from bags (slotlifter_node.ros_codecs)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from slotlifter_node import messages, ros_codecs
from slotlifter_node.frames import CameraFrame
from slotlifter_node.geometry.camera import Camera, look_at

RNG = np.random.default_rng(0)
RGB = RNG.integers(0, 256, size=(6, 8, 3), dtype=np.uint8)


def _image(pixels: np.ndarray, encoding: str, padding: int = 0, bigendian: bool = False):
    """A sensor_msgs/Image holding `pixels` row by row, each row followed by `padding` bytes."""
    height, width = pixels.shape[:2]
    if bigendian:
        pixels = pixels.astype(pixels.dtype.newbyteorder(">"))
    rows = pixels.reshape(height, -1).view(np.uint8).reshape(height, -1)
    padded = np.concatenate([rows, np.zeros((height, padding), np.uint8)], axis=1)
    return messages.new_message(messages.IMAGE, header=messages.header(5, "cam"), height=height, width=width,
                                encoding=encoding, is_bigendian=int(bigendian), step=padded.shape[1], data=padded.reshape(-1))


@pytest.mark.parametrize("encoding, pixels", [
    ("rgb8", RGB), ("bgr8", RGB[..., ::-1]), ("rgba8", np.dstack([RGB, np.full(RGB.shape[:2], 7, np.uint8)])),
    ("bgra8", np.dstack([RGB[..., ::-1], np.zeros(RGB.shape[:2], np.uint8)])),
    ("rgb16", RGB.astype(np.uint16) << 8),
])
def test_colour_encodings_decode_to_the_same_rgb(encoding, pixels):
    decoded = ros_codecs.image_to_rgb(_image(np.ascontiguousarray(pixels), encoding, padding=3), "test")
    np.testing.assert_array_equal(decoded, RGB)


def test_mono_and_big_endian_mono16():
    gray = RGB[..., 0]
    np.testing.assert_array_equal(ros_codecs.image_to_rgb(_image(gray, "mono8"), "t"), np.dstack([gray] * 3))
    wide = gray.astype(np.uint16) << 8
    np.testing.assert_array_equal(ros_codecs.image_to_rgb(_image(wide, "mono16", bigendian=True), "t")[..., 1], gray)


@pytest.mark.parametrize("pattern", ["rggb", "bggr", "gbrg", "grbg"])
def test_bayer_patterns_recover_a_flat_colour(pattern):
    colour = {"r": 200, "g": 120, "b": 40}
    mosaic = np.zeros((8, 8), np.uint8)
    for index, channel in enumerate(pattern):
        mosaic[index // 2::2, index % 2::2] = colour[channel]
    decoded = ros_codecs.image_to_rgb(_image(mosaic, f"bayer_{pattern}8"), "t")
    np.testing.assert_allclose(decoded[3, 3], (200, 120, 40), atol=2)


def test_yuv422_matches_opencv():
    uyvy = RNG.integers(16, 235, size=(4, 8, 2), dtype=np.uint8)
    expected = cv2.cvtColor(uyvy, cv2.COLOR_YUV2RGB_UYVY)
    np.testing.assert_array_equal(ros_codecs.image_to_rgb(_image(uyvy, "yuv422"), "t"), expected)


def test_depth_16uc1_is_millimetres_with_zero_as_none():
    depth_mm = np.array([[0, 1000], [1500, 65535]], np.uint16)
    depth = ros_codecs.image_to_depth(_image(depth_mm, "16UC1"), "t")
    assert np.isnan(depth[0, 0])
    np.testing.assert_allclose(depth[1, 0], 1.5)
    metres = np.array([[0.5, np.inf]], np.float32)
    assert np.isnan(ros_codecs.image_to_depth(_image(metres, "32FC1"), "t")[0, 1])


def test_bad_images_name_the_problem():
    with pytest.raises(ros_codecs.RosDecodeError, match="unsupported image encoding 'nv12'"):
        ros_codecs.image_to_rgb(_image(RGB, "nv12"), "cam0 image")
    short = _image(RGB, "rgb8")
    short.data = short.data[:-10]
    with pytest.raises(ros_codecs.RosDecodeError, match="cam0 image: rgb8 image 8x6"):
        ros_codecs.image_to_rgb(short, "cam0 image")
    with pytest.raises(ros_codecs.RosDecodeError, match="depth encoding"):
        ros_codecs.image_to_rgb(_image(np.zeros((2, 2), np.float32), "32FC1"), "t")


@pytest.mark.parametrize("image_format", ["jpeg", "png"])
def test_compressed_round_trip(image_format):
    smooth = np.dstack([np.tile(np.linspace(0, 255, 16, dtype=np.uint8), (16, 1))] * 3)
    message = ros_codecs.rgb_to_compressed(smooth, 7, "cam", image_format)
    decoded = ros_codecs.compressed_to_rgb(message, "t")
    assert np.abs(decoded.astype(int) - smooth).max() <= (8 if image_format == "jpeg" else 0)
    message.data = message.data[:20]
    with pytest.raises(ros_codecs.RosDecodeError, match="could not decode"):
        ros_codecs.compressed_to_rgb(message, "t")


def test_camera_info_round_trip_through_messages_builder():
    pose = look_at(np.array([0.5, 0.2, 0.6]), np.zeros(3))
    camera = Camera("cam0", 64, 48, np.array([[50.0, 0, 32], [0, 51.0, 24], [0, 0, 1]]), pose, np.array([0.1, -0.02, 0, 0, 0.001]))
    decoded = ros_codecs.camera_info_to_camera(messages.camera_info(camera, 3), "cam0", pose, "t")
    np.testing.assert_allclose(decoded.K, camera.K)
    np.testing.assert_allclose(decoded.dist, camera.dist)
    assert (decoded.width, decoded.height) == (64, 48)


def test_fisheye_and_broken_intrinsics_are_refused():
    camera = Camera("cam0", 64, 48, np.diag([50.0, 50.0, 1.0]), np.eye(4), np.array([0.1, 0.0, 0.0, 0.0]))
    info = messages.camera_info(camera, 0)
    info.distortion_model = "equidistant"
    with pytest.raises(ros_codecs.RosDecodeError, match="equidistant"):
        ros_codecs.camera_info_to_camera(info, "cam0", np.eye(4), "cam0 camera_info")
    info = messages.camera_info(Camera("cam0", 64, 48, np.diag([50.0, 50.0, 1.0]), np.eye(4)), 0)
    info.k = np.zeros(9)
    with pytest.raises(ros_codecs.RosDecodeError, match="not a valid intrinsic matrix"):
        ros_codecs.camera_info_to_camera(info, "cam0", np.eye(4), "cam0 camera_info")


def test_tf_chains_resolve_to_the_world_frame():
    base = look_at(np.array([1.0, 0.0, 0.5]), np.zeros(3))
    optical_in_base = np.eye(4)
    optical_in_base[:3, 3] = (0.0, 0.1, 0.0)
    transforms = [
        ros_codecs.matrix_to_transform_stamped(optical_in_base, "cam0_link", "cam0_optical", 0),
        ros_codecs.matrix_to_transform_stamped(base, "world", "/cam0_link", 0),
        ros_codecs.matrix_to_transform_stamped(np.eye(4), "elsewhere", "orphan", 0),
    ]
    poses = ros_codecs.resolve_frames(transforms, "world")
    np.testing.assert_allclose(poses["cam0_optical"], base @ optical_in_base, atol=1e-9)
    assert "orphan" not in poses


def test_messages_camera_image_decodes_with_replay_decoder():
    camera = Camera("cam0", 8, 6, np.diag([5.0, 5.0, 1.0]), np.eye(4))
    message = messages.camera_image(CameraFrame(RGB, camera, 11))
    np.testing.assert_array_equal(ros_codecs.image_to_rgb(message, "t"), RGB)
