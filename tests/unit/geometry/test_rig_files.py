"""Rig files: the shipped sim rigs load with the promised geometry; bad files fail clearly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from slotlifter_node.geometry.conventions import (
    body_pose_from_optical,
    opencv_to_opengl_pose,
    opengl_to_opencv_pose,
    optical_pose_from_body,
)
from slotlifter_node.geometry.rig import RigFileError, load_rig, save_rig

RIGS = Path(__file__).resolve().parents[3] / "calibration" / "rigs"
TABLE_CENTRE = np.zeros(3)


def _orbit(camera) -> tuple[float, float]:
    offset = camera.center - TABLE_CENTRE
    return float(np.linalg.norm(offset)), float(np.degrees(np.arcsin(offset[2] / np.linalg.norm(offset))))


def test_four_camera_rig_matches_its_spec():
    rig = load_rig(RIGS / "sim-tabletop-4cam.yaml")
    assert rig.camera_names == ("cam0", "cam1", "cam2", "cam3")
    for camera in rig.cameras:
        distance, elevation = _orbit(camera)
        assert 0.5 <= distance <= 1.0 and 30 <= elevation <= 60, camera.name
        assert camera.width == camera.height  # square, so --size S gives S x S
        # the table centre is in front of the camera, near the image centre
        pixel, z = camera.project(TABLE_CENTRE[None])
        assert z[0] > 0 and np.all(np.abs(pixel[0] - camera.width / 2) < camera.width * 0.1)
    box = rig.scene_box
    assert box.half_extent == pytest.approx(0.3) and box.center[2] == pytest.approx(0.115)


def test_ring_rig_has_eight_cameras_all_around():
    rig = load_rig(RIGS / "sim-tabletop-8cam-ring.yaml")
    azimuths = sorted(np.degrees(np.arctan2(c.center[1], c.center[0])) % 360 for c in rig.cameras)
    assert len(azimuths) == 8 and np.max(np.diff(azimuths)) < 60


def test_save_load_round_trip_with_rig_pose(tmp_path):
    rig = load_rig(RIGS / "sim-tabletop-4cam.yaml")
    moved = np.eye(4)
    moved[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    moved[:3, 3] = [0.5, 0.2, 0.7]
    placed = type(rig)(rig.name, "base_link", rig.cameras, moved @ np.eye(4), rig.workspace_min, rig.workspace_max)
    save_rig(placed, tmp_path / "rig.yaml")
    back = load_rig(tmp_path / "rig.yaml")
    assert back.frame_id == "base_link"
    np.testing.assert_allclose(back.rig_to_world, moved, atol=1e-12)
    for a, b in zip(back.cameras, placed.cameras):
        np.testing.assert_allclose(a.cam_to_world, b.cam_to_world, atol=1e-12)
        np.testing.assert_array_equal(a.K, b.K)


def test_subset_keeps_order_and_rejects_unknown_names():
    rig = load_rig(RIGS / "sim-tabletop-8cam-ring.yaml")
    assert rig.subset(["cam5", "cam0", "cam2"]).camera_names == ("cam5", "cam0", "cam2")
    with pytest.raises(KeyError, match="no camera 'cam9'"):
        rig.subset(["cam9"])


def _broken(tmp_path, edit) -> Path:
    content = yaml.safe_load((RIGS / "sim-tabletop-4cam.yaml").read_text())
    edit(content)
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(content))
    return path


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda c: c["cameras"][1].pop("K"), r"broken\.yaml: camera 'cam1': missing field 'K'"),
        (lambda c: c["cameras"][2]["K"][0].__setitem__(0, float("nan")), r"camera 'cam2': field 'K' contains NaN"),
        (lambda c: c["cameras"][0].__setitem__("width", 0), r"camera 'cam0': field 'width' must be a positive image size"),
        (lambda c: c["cameras"][3]["pose_in_rig"]["rotation"][0].__setitem__(0, 2.0), r"camera 'cam3': pose_in_rig: field 'rotation' is not a rotation"),
        (lambda c: c["cameras"][1]["pose_in_rig"].__setitem__("translation", [0.0, 1.0]), r"camera 'cam1': pose_in_rig: field 'translation' should have shape \(3,\)"),
        (lambda c: c["cameras"][0].__setitem__("dist", [0.1, 0.2, 0.0]), r"camera 'cam0': field 'dist' needs 0, 4, 5"),
        (lambda c: c["cameras"][0].__setitem__("height", "tall"), r"camera 'cam0': field 'height' should be a int"),
        (lambda c: c["cameras"][1].__setitem__("name", "cam0"), r"camera names must be unique"),
        (lambda c: c.pop("workspace"), r"broken\.yaml: missing field 'workspace'"),
    ],
)
def test_bad_rig_files_name_file_camera_and_field(tmp_path, edit, message):
    with pytest.raises(RigFileError, match=message):
        load_rig(_broken(tmp_path, edit))


def test_mirrored_rotation_is_refused(tmp_path):
    path = _broken(tmp_path, lambda c: c["cameras"][0]["pose_in_rig"].__setitem__("rotation", [[1, 0, 0], [0, 1, 0], [0, 0, -1]]))
    with pytest.raises(RigFileError, match="camera 'cam0'.*det = -1"):
        load_rig(path)


def test_axis_conventions_round_trip():
    rig = load_rig(RIGS / "sim-tabletop-4cam.yaml")
    pose = rig.cameras[0].cam_to_world
    np.testing.assert_allclose(opengl_to_opencv_pose(opencv_to_opengl_pose(pose)), pose, atol=1e-12)
    np.testing.assert_allclose(optical_pose_from_body(body_pose_from_optical(pose)), pose, atol=1e-12)
    gl = opencv_to_opengl_pose(pose)
    # an OpenGL camera looks along its -z: the same direction as the OpenCV camera's +z
    np.testing.assert_allclose(-gl[:3, 2], pose[:3, 2], atol=1e-12)
    body = body_pose_from_optical(pose)
    # a ROS body frame looks along +x, with z up-ish (optical y points down)
    np.testing.assert_allclose(body[:3, 0], pose[:3, 2], atol=1e-12)
    np.testing.assert_allclose(body[:3, 2], -pose[:3, 1], atol=1e-12)
