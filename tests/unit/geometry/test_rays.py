"""geometry.rays: the torch camera maths agree with OpenCV and with the numpy Camera."""

from __future__ import annotations

import cv2
import numpy as np
import torch

from slotlifter_node.geometry.camera import Camera, look_at
from slotlifter_node.geometry.rays import camera_grid_rays, in_image, pixel_rays, project_points


def _random_cameras(rng: np.random.Generator, count: int) -> list[Camera]:
    cameras = []
    for index in range(count):
        eye = rng.uniform(-3, 3, size=3) + np.array([0.0, 0.0, 4.0])
        pose = look_at(eye, rng.uniform(-0.3, 0.3, size=3))
        fx, fy = rng.uniform(40, 120, size=2)  # no skew: OpenCV's model has none
        K = np.array([[fx, 0.0, rng.uniform(28, 36)], [0, fy, rng.uniform(20, 28)], [0, 0, 1]])
        cameras.append(Camera(f"cam{index}", 64, 48, K, pose))
    return cameras


def test_projection_matches_cv2_project_points():
    rng = np.random.default_rng(0)
    cameras = _random_cameras(rng, 5)
    points = rng.uniform(-1, 1, size=(200, 3))
    uv, z = project_points(
        torch.tensor(points)[None],
        torch.tensor(np.stack([c.K for c in cameras]))[None],
        torch.tensor(np.stack([c.cam_to_world for c in cameras]))[None],
    )
    for view, camera in enumerate(cameras):
        world_to_cam = camera.world_to_cam
        rvec, _ = cv2.Rodrigues(world_to_cam[:3, :3])
        expected, _ = cv2.projectPoints(points, rvec, world_to_cam[:3, 3], camera.K, np.zeros(5))
        np.testing.assert_allclose(uv[0, view].numpy(), expected.reshape(-1, 2), atol=1e-6)
        np.testing.assert_allclose(z[0, view].numpy(), (points @ world_to_cam[:3, :3].T + world_to_cam[:3, 3])[:, 2], atol=1e-9)


def test_pixel_ray_point_pixel_round_trip():
    rng = np.random.default_rng(1)
    cameras = _random_cameras(rng, 3)
    K = torch.tensor(np.stack([c.K for c in cameras]))[None]
    pose = torch.tensor(np.stack([c.cam_to_world for c in cameras]))[None]
    pixels = torch.tensor(rng.uniform(0, 48, size=(1, 3, 100, 2)))
    origins, directions = pixel_rays(K, pose, pixels)
    distance = torch.tensor(rng.uniform(0.5, 6.0, size=(1, 3, 100, 1)))
    points = origins + distance * directions  # [1, 3, 100, 3]
    for view in range(3):
        uv, z = project_points(points[:, view], K[:, view : view + 1], pose[:, view : view + 1])
        torch.testing.assert_close(uv[0, 0], pixels[0, view], atol=1e-8, rtol=0)
        assert (z > 0).all()
    torch.testing.assert_close(directions.norm(dim=-1), torch.ones(1, 3, 100, dtype=torch.float64))


def test_grid_rays_match_numpy_camera():
    camera = _random_cameras(np.random.default_rng(2), 1)[0]
    origins, directions = camera_grid_rays(torch.tensor(camera.K), torch.tensor(camera.cam_to_world), camera.height, camera.width)
    expected_origins, expected_directions = camera.pixel_rays()
    np.testing.assert_allclose(directions.numpy(), expected_directions, atol=1e-12)
    np.testing.assert_allclose(origins.numpy(), expected_origins, atol=1e-12)


def test_visibility_false_behind_camera_and_outside_image():
    camera = Camera("front", 40, 30, np.array([[50.0, 0, 20], [0, 50.0, 15], [0, 0, 1]]), np.eye(4))
    points = torch.tensor(
        [
            [0.0, 0.0, 2.0],  # on the optical axis, in front: visible
            [0.0, 0.0, -2.0],  # behind the camera
            [0.1, 0.1, -2.0],  # behind, even though its projection lands inside the image
            [5.0, 0.0, 2.0],  # in front, right of the image
            [0.0, -5.0, 2.0],  # in front, above the image
        ],
        dtype=torch.float64,
    )[None]
    uv, z = project_points(points, torch.tensor(camera.K)[None, None], torch.tensor(camera.cam_to_world)[None, None])
    assert 0 <= uv[0, 0, 2, 0] <= 40 and 0 <= uv[0, 0, 2, 1] <= 30  # the trap of case 3 is real
    assert in_image(uv, z, 30, 40)[0, 0].tolist() == [True, False, False, False, False]
