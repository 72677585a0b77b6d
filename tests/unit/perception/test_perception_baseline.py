"""The RANSAC + DBSCAN baseline on depth of the analytic scene (real open3d, exact depth)."""

from __future__ import annotations

import dataclasses

import numpy as np
import open3d as o3d
import pytest

from perception_scene import SCENE_BOX, SEPARATED, TOUCHING, frame_set, ring_cameras
from slotlifter_node.frames import FrameSet
from slotlifter_node.perception import PerceptionInputError
from slotlifter_node.perception.baseline import BaselineConfig, ClusteringBaseline


@pytest.fixture(autouse=True)
def fixed_ransac_seed():
    o3d.utility.random.seed(0)


def test_separated_objects_are_found_with_their_masks():
    frames, truth = frame_set(SEPARATED, ring_cameras(128))
    result = ClusteringBaseline(BaselineConfig(), SCENE_BOX).process(frames)

    assert len(result.objects) == len(SEPARATED)
    for obj in result.objects:
        sphere = min(SEPARATED, key=lambda s: np.linalg.norm(s.center - obj.centroid))
        index = SEPARATED.index(sphere) + 1
        # the cloud is the visible cap above the table: its centre sits within a radius of the sphere's
        assert np.linalg.norm(obj.centroid[:2] - sphere.center[:2]) < 0.01
        assert np.all(np.median(obj.colors, axis=0) == sphere.colour)
        for name, mask in obj.masks.items():
            expected = truth[name] == index
            assert (mask & expected).sum() / (mask | expected).sum() > 0.8
            assert np.all(result.labels[name][mask] == obj.track_id)
    assert result.background is not None and np.abs(result.background.points[:, 2]).max() < 0.01


def test_touching_objects_merge_into_one_cluster():
    """The weakness the learned pipeline is compared on."""
    frames, _ = frame_set(TOUCHING, ring_cameras(96))
    assert len(ClusteringBaseline(BaselineConfig(), SCENE_BOX).process(frames).objects) == 1


def test_frames_without_depth_are_refused():
    frames, _ = frame_set(SEPARATED, ring_cameras(64))
    no_depth = FrameSet({**frames.frames, "cam1": dataclasses.replace(frames.frames["cam1"], depth=None)}, frames.expected_cameras, 0, 0)
    with pytest.raises(PerceptionInputError, match="cam1"):
        ClusteringBaseline(BaselineConfig(), SCENE_BOX).process(no_depth)


def test_voxel_groups_match_open3ds_voxel_down_sampling():
    from slotlifter_node.perception.clouds import voxel_groups

    points = np.random.default_rng(0).uniform(-0.1, 0.2, size=(5000, 3))
    centroids, voxel_of_point = voxel_groups(points, 0.01)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    expected = np.asarray(cloud.voxel_down_sample_and_trace(0.01, points.min(axis=0) - 0.01, points.max(axis=0) + 0.01)[0].points)
    by_rows = lambda array: array[np.lexsort(array.T)]  # noqa: E731
    assert len(centroids) == len(expected)
    np.testing.assert_allclose(by_rows(centroids), by_rows(expected), atol=1e-9)
    np.testing.assert_allclose(centroids[voxel_of_point], points, atol=0.01 * np.sqrt(3))  # each point lies in its voxel
