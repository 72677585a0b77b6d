"""Renderer geometry: depth lands on the meshes, ids name the mesh hit, masks hold the objects."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import load_rig
from slotlifter_sim.config import RenderSettings
from slotlifter_sim.renderer import SceneRenderer, render_views
from slotlifter_sim.scenes import Lighting, Scene, TexturedPlane, make_scene

RIG = Path(__file__).resolve().parents[3] / "calibration" / "rigs" / "sim-tabletop-4cam.yaml"


@pytest.fixture(scope="module")
def rendered():
    scene = make_scene(11)
    cameras = load_rig(RIG).resized(128, 128).cameras
    return scene, cameras, render_views(scene, cameras)


def _back_project(camera: Camera, depth: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Pixel centres with z-depth -> world points, using only K and the pose (and dist)."""
    origins, directions = camera.pixel_rays()
    forward = camera.cam_to_world[:3, 2]
    ray_distance = depth.reshape(-1) / (directions @ forward)
    points = origins + ray_distance[:, None] * directions
    return points[mask.reshape(-1)]


def test_depth_lands_on_the_mesh_that_the_instance_id_names(rendered):
    scene, cameras, views = rendered
    meshes = {obj.object_id: obj.world_mesh() for obj in scene.objects}
    for camera in cameras:
        view = views[camera.name]
        assert view.rgb.shape == (128, 128, 3) and view.depth.dtype == np.float32
        for object_id, mesh in meshes.items():
            mask = view.instance == object_id
            if not mask.any():
                continue
            points = _back_project(camera, view.depth, mask)
            _, distance, _ = trimesh.proximity.closest_point(mesh, points)
            assert distance.max() < 1e-3, (camera.name, object_id, distance.max())
        table = (view.instance == 0) & np.isfinite(view.depth)
        assert np.abs(_back_project(camera, view.depth, table)[:, 2]).max() < 1e-3


def test_object_points_project_inside_their_masks_where_visible(rendered):
    scene, cameras, views = rendered
    checked = 0
    for obj in scene.objects:
        points = trimesh.sample.sample_surface(obj.world_mesh(), 400, seed=0)[0]
        points = points[points[:, 2] > 3e-3]  # where an object meets the table, depth cannot tell them apart
        for camera in cameras:
            pixels, z = camera.project(points)
            col, row = np.floor(pixels).astype(int).T
            inside = (z > 0) & (col >= 0) & (col < camera.width) & (row >= 0) & (row < camera.height)
            col, row, z = col[inside], row[inside], z[inside]
            # seen = not occluded: the surface the pixel-centre ray hit is at the point's depth
            seen = np.abs(views[camera.name].depth[row, col] - z) < 2e-3
            instance = views[camera.name].instance[row[seen], col[seen]]
            checked += seen.sum()
            # points on a silhouette may share a pixel with a touching neighbour at equal depth
            assert np.mean(instance == obj.object_id) > 0.98, (obj.object_id, camera.name)
    assert checked > 500


def test_lens_distortion_moves_pixels_as_the_camera_model_says():
    scene = make_scene(11)
    camera = load_rig(RIG).resized(128, 128).cameras[0]
    distorted = Camera(camera.name, 128, 128, camera.K, camera.cam_to_world, dist=[-0.25, 0.08, 0.001, -0.001, 0.0])
    view = SceneRenderer(scene).render(distorted)
    assert not np.array_equal(view.instance, SceneRenderer(scene).render(camera).instance)
    for obj in scene.objects:
        mask = view.instance == obj.object_id
        if mask.sum() < 20:
            continue
        points = _back_project(distorted, view.depth, mask)
        pixels, _ = distorted.project(points)
        centres = np.argwhere(mask)[:, ::-1] + 0.5
        np.testing.assert_allclose(pixels, centres, atol=1e-3)


def test_textured_plane_shows_its_image_unmirrored_in_the_board_frame():
    texture = np.zeros((2, 2, 3), np.uint8)
    texture[0, 0], texture[0, 1], texture[1, 0], texture[1, 1] = [255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]
    board = TexturedPlane(np.eye(4), (0.2, 0.2), texture)
    scene = Scene(0, (), (board,), Lighting((0.0, 0.0, -1.0), ambient=1.0, specular=0.0), (0.0, 0.0, 0.0))
    pose = np.eye(4)
    pose[2, 3] = -0.5  # behind the board's -z side, axes as the board's: OpenCV's board view
    camera = Camera("c", 40, 40, [[200.0, 0, 20], [0, 200.0, 20], [0, 0, 1]], pose)
    rgb = SceneRenderer(scene).render(camera).rgb
    assert rgb[10, 10].tolist() == [255, 0, 0] and rgb[10, 30].tolist() == [0, 255, 0]
    assert rgb[30, 10].tolist() == [0, 0, 255] and rgb[30, 30].tolist() == [255, 255, 255]


def test_shadows_darken_and_supersampling_only_smooths_colour():
    scene = make_scene(2)
    camera = load_rig(RIG).resized(64, 64).cameras[1]
    plain = SceneRenderer(scene).render(camera)
    no_shadow = SceneRenderer(scene, RenderSettings(shadows=False)).render(camera)
    assert (plain.rgb.astype(int).sum(-1) <= no_shadow.rgb.astype(int).sum(-1)).all()
    assert (plain.rgb != no_shadow.rgb).any()
    smooth = SceneRenderer(scene, RenderSettings(supersample=3)).render(camera)
    np.testing.assert_array_equal(smooth.instance, plain.instance)
    np.testing.assert_array_equal(smooth.depth, plain.depth)
    difference = np.abs(smooth.rgb.astype(int) - plain.rgb.astype(int))
    assert 0 < difference.mean() < 10
