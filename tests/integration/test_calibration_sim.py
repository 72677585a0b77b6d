"""Calibration recovers a simulated rig: the real renderer draws a ChArUco board in many poses
through cameras with known intrinsics, distortion and poses; `slotlifter calibrate run` on those
images must get them back (issue 8: RMS < 0.3 px, focal lengths within 0.5 %, camera positions
within 2 mm, rotations within 0.2 degrees)."""

from __future__ import annotations

import argparse

import cv2
import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from slotlifter_calibration.board import BoardSpec, board_image
from slotlifter_node.cli import calibrate as calibrate_cli
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import load_rig
from slotlifter_sim.renderer import RenderSettings, SceneRenderer
from slotlifter_sim.rigs import orbit_pose
from slotlifter_sim.scenes import Lighting, Scene, TexturedPlane

# large squares and a 4x4-bit dictionary so markers stay readable at 640x480 from 0.6-0.9 m
BOARD = BoardSpec(squares_x=8, squares_y=6, square_length=0.045, marker_length=0.033, dictionary="DICT_4X4_50")
BOARD_YAML = {"squares_x": 8, "squares_y": 6, "square_length": 0.045, "marker_length": 0.033, "dictionary": "DICT_4X4_50"}
TEXTURE_PX_PER_SQUARE = 64
MARGIN_SQUARES = 0.5  # white border around the printed pattern
BOARD_POSES = 18
SUPERSAMPLE = 2  # anti-aliased board edges, as a real lens and sensor blur them
FACE_UP = np.diag([1.0, -1.0, -1.0, 1.0])  # board frame z (into the board) points down at the table


def true_rig() -> tuple[Camera, ...]:
    """Three cameras around a table, each with its own focal length and lens distortion."""
    placements = [(30.0, 50.0, 0.65), (150.0, 40.0, 0.75), (270.0, 55.0, 0.7)]
    focals = [(610.0, 612.0), (585.0, 583.0), (640.0, 641.0)]
    distortions = [[-0.12, 0.06, 0.0005, -0.0004, 0.0], [-0.08, 0.02, -0.0003, 0.0002, 0.0], [0.05, -0.03, 0.0, 0.0003, 0.0]]
    return tuple(
        Camera(f"cam{index}", 640, 480, np.array([[fx, 0, 320 + 4 * index], [0, fy, 240 - 3 * index], [0, 0, 1]]),
               orbit_pose(azimuth, elevation, distance, np.zeros(3)), np.array(dist))
        for index, ((azimuth, elevation, distance), (fx, fy), dist) in enumerate(zip(placements, focals, distortions)))


def board_poses(count: int, seed: int = 0) -> list[np.ndarray]:
    """board_to_world: the board near the table centre, tilted up to 25 degrees, any yaw."""
    rng = np.random.default_rng(seed)
    width, height = BOARD.size_m
    poses = []
    for _ in range(count):
        tilt_axis = np.array([*rng.normal(size=2), 0.0])
        tilt = Rotation.from_rotvec(tilt_axis / np.linalg.norm(tilt_axis) * np.radians(rng.uniform(0, 25)))
        rotation = tilt * Rotation.from_euler("z", rng.uniform(0, 360), degrees=True)
        pose = np.eye(4)
        pose[:3, :3] = rotation.as_matrix() @ FACE_UP[:3, :3]
        centre = np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.08, 0.08), rng.uniform(0.0, 0.12)])
        pose[:3, 3] = centre - pose[:3, :3] @ np.array([width / 2, height / 2, 0.0])
        poses.append(pose)
    return poses


def board_scene(board_to_world: np.ndarray) -> Scene:
    texture = board_image(BOARD, TEXTURE_PX_PER_SQUARE, int(MARGIN_SQUARES * TEXTURE_PX_PER_SQUARE))
    width, height = BOARD.size_m
    margin = MARGIN_SQUARES * BOARD.square_length
    # the renderer's plane frame is centred on the plane, the board frame at its pattern's corner
    plane_to_world = board_to_world.copy()
    plane_to_world[:3, 3] = board_to_world[:3, :3] @ np.array([width / 2, height / 2, 0.0]) + board_to_world[:3, 3]
    plane = TexturedPlane(plane_to_world, (width + 2 * margin, height + 2 * margin), np.repeat(texture[..., None], 3, axis=2))
    return Scene(0, (), (plane,), Lighting((0.0, 0.0, 1.0), ambient=1.0, specular=0.0), (0.35, 0.35, 0.35))


def render_calibration_folder(root, cameras: tuple[Camera, ...], poses: list[np.ndarray], supersample: int = SUPERSAMPLE) -> None:
    settings = RenderSettings(supersample=supersample, shadows=False, specular=False)
    for camera in cameras:
        (root / camera.name).mkdir(parents=True)
    for index, pose in enumerate(poses):
        renderer = SceneRenderer(board_scene(pose), settings)
        for camera in cameras:
            rgb = renderer.render(camera).rgb
            cv2.imwrite(str(root / camera.name / f"{index:03d}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


def run_cli(*argv: str) -> int:
    parser = argparse.ArgumentParser()
    calibrate_cli.add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["calibrate", *argv])
    return args.func(args)


def rotation_error_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(Rotation.from_matrix(a[:3, :3].T @ b[:3, :3]).magnitude()))


@pytest.mark.slow
def test_calibration_recovers_the_simulated_rig(tmp_path):
    cameras = true_rig()
    render_calibration_folder(tmp_path / "images", cameras, board_poses(BOARD_POSES))
    (tmp_path / "board.yaml").write_text(yaml.safe_dump(BOARD_YAML))
    out = tmp_path / "rig.yaml"
    assert run_cli("run", "--images", str(tmp_path / "images"), "--board", str(tmp_path / "board.yaml"),
                   "--out", str(out), "--world-view", "000") == 0

    rig = load_rig(out)
    report = yaml.safe_load((tmp_path / "rig.calibration" / "report.yaml").read_text())
    assert report["rms_px"] < 0.3
    assert all(camera["rms_px"] < 0.3 for camera in report["cameras"])
    # the world frame is the table frame the board of view 000 defines; express the truth in it
    board_on_table = board_poses(BOARD_POSES)[0] @ FACE_UP
    world_from_truth = np.linalg.inv(board_on_table)
    for truth in cameras:
        estimate = rig.camera(truth.name)
        assert np.allclose(estimate.K[[0, 1], [0, 1]], truth.K[[0, 1], [0, 1]], rtol=0.005), truth.name
        truth_pose = world_from_truth @ truth.cam_to_world
        assert np.linalg.norm(estimate.center - truth_pose[:3, 3]) < 0.002, truth.name
        assert rotation_error_deg(estimate.cam_to_world, truth_pose) < 0.2, truth.name
    for name in ("corners.png", "camera_info/cam0.yaml"):
        assert (tmp_path / "rig.calibration" / name).is_file()
