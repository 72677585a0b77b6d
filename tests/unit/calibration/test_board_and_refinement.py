"""Board specs, corner detection on a drawn board, the refinement's projection, report files."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml

from slotlifter_calibration.board import BoardSpec, BoardSpecError, CornerDetector, board_image, corner_positions, load_board, write_printable
from slotlifter_calibration.calibrate import project_with_distortion
from slotlifter_calibration.inputs import InputError, _ViewGrouper, camera_name_for_topic, folder_images
from slotlifter_calibration.report import camera_info_content
from slotlifter_node.geometry.camera import Camera, look_at

SPEC = BoardSpec(7, 5, 0.04, 0.03, "DICT_5X5_100")


def test_shipped_board_spec_loads():
    from slotlifter_node.cli.calibrate import DEFAULT_BOARD

    spec = load_board(DEFAULT_BOARD)
    assert spec.size_m == pytest.approx((0.27, 0.18))


@pytest.mark.parametrize("content, message", [
    ({"squares_x": 7, "squares_y": 5, "square_length": 0.04}, "missing field(s) ['marker_length']"),
    ({"squares_x": 7, "squares_y": 5, "square_length": 0.04, "marker_length": 0.05}, "smaller than square_length"),
    ({"squares_x": "7", "squares_y": 5, "square_length": 0.04, "marker_length": 0.03}, "'squares_x' must be int"),
    ({"squares_x": 7, "squares_y": 5, "square_length": 0.04, "marker_length": 0.03, "dictionary": "DICT_9X9"}, "not a cv2.aruco"),
    ({"squares_x": 30, "squares_y": 30, "square_length": 0.04, "marker_length": 0.03, "dictionary": "DICT_4X4_50"}, "needs 450 markers"),
    ({"squares_x": 7, "squares_y": 5, "square_length": 0.04, "marker_length": 0.03, "colour": "red"}, "unknown field(s) ['colour']"),
])
def test_bad_board_specs_name_the_file_and_field(tmp_path, content, message):
    path = tmp_path / "board.yaml"
    path.write_text(yaml.safe_dump(content))
    with pytest.raises(BoardSpecError) as error:
        load_board(path)
    assert str(path) in str(error.value) and message in str(error.value)


def test_detected_corners_follow_the_project_pixel_convention():
    """On the drawn board itself, corner (x, y) metres sits at pixel (x, y) * px/m: no half-pixel shift."""
    pixels_per_square = 60
    corners = CornerDetector(SPEC).detect(board_image(SPEC, pixels_per_square))
    assert len(corners) == SPEC.corner_count
    error = corners.pixels - corner_positions(SPEC)[corners.ids, :2] * pixels_per_square / SPEC.square_length
    assert np.abs(error.mean(axis=0)).max() < 0.05  # a convention slip would show as 0.5
    assert np.abs(error).max() < 0.25  # sub-pixel refinement on hard-edged synthetic squares


def test_printable_png_has_true_size_at_its_dpi(tmp_path):
    from PIL import Image

    out = write_printable(SPEC, tmp_path / "board.png", dpi=200, margin_mm=0)
    with Image.open(out) as image:
        assert image.size == (round(0.28 / 0.0254 * 200 / 7) * 7, round(0.04 / 0.0254 * 200) * 5)
        assert image.info["dpi"][0] == pytest.approx(200, abs=0.01)


def test_vectorised_projection_matches_camera_project():
    camera = Camera("c", 640, 480, [[600, 0, 321], [0, 605, 239], [0, 0, 1]], look_at(np.array([0.3, -0.2, 0.6]), np.zeros(3)),
                    [-0.12, 0.05, 0.001, -0.0008, 0.01])
    points = np.random.default_rng(0).uniform(-0.15, 0.15, (50, 3))
    expected, _ = camera.project(points)
    points_cam = points @ camera.world_to_cam[:3, :3].T + camera.world_to_cam[:3, 3]
    intrinsics = np.tile([600, 605, 321, 239, -0.12, 0.05, 0.001, -0.0008, 0.01], (50, 1))
    assert np.abs(project_with_distortion(points_cam, intrinsics) - expected).max() < 1e-9


def test_camera_info_uses_ros_pixel_centres():
    camera = Camera("front", 640, 480, [[600, 0, 320.5], [0, 600, 240.5], [0, 0, 1]], np.eye(4), [0.1, 0, 0, 0, 0])
    info = camera_info_content(camera)
    assert info["camera_matrix"]["data"] == [600, 0, 320, 0, 600, 240, 0, 0, 1]
    assert info["projection_matrix"]["data"][:4] == [600, 0, 320, 0]
    assert info["distortion_model"] == "plumb_bob" and info["distortion_coefficients"]["cols"] == 5


def test_image_folder_layout_and_errors(tmp_path):
    with pytest.raises(InputError, match="one sub-folder of images per camera"):
        folder_images(tmp_path)
    for camera in ("a", "b"):
        (tmp_path / camera).mkdir()
        for view in ("000", "001"):
            cv2.imwrite(str(tmp_path / camera / f"{view}.png"), np.full((4, 6, 3), 255, np.uint8))
    (tmp_path / "a" / "notes.txt").write_text("ignored")
    images = list(folder_images(tmp_path))
    assert [(image.camera, image.view, image.image.shape) for image in images] == [
        ("a", "000", (4, 6, 3)), ("a", "001", (4, 6, 3)), ("b", "000", (4, 6, 3)), ("b", "001", (4, 6, 3))]


def test_bag_views_group_by_stamp_and_skip_near_duplicates():
    grouper = _ViewGrouper(slop_ns=5_000_000, min_interval_ns=400_000_000)
    stream = [("a", 0), ("b", 2_000_000), ("a", 100_000_000), ("b", 101_000_000),  # second view too soon
              ("a", 500_000_000), ("a", 501_000_000), ("b", 600_000_000), ("a", 1_000_000_000), ("b", 1_003_000_000)]
    views = [view for camera, stamp in stream for view in grouper.add(camera, stamp, f"{camera}@{stamp}")] + grouper.flush()
    assert [(view, sorted(group)) for view, group in views] == [
        (f"{0:019d}", ["a", "b"]), (f"{500_000_000:019d}", ["a"]), (f"{1_000_000_000:019d}", ["a", "b"])]


def test_camera_names_from_topics():
    assert camera_name_for_topic("/front/color/image_raw") == "front_color"
    assert camera_name_for_topic("/cam0/image_raw/compressed") == "cam0"
