"""The example grasp client's geometry on clouds whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from slotlifter_node import messages
from slotlifter_node.examples.grasp_client import grasp_candidate, grasp_candidates
from slotlifter_node.frames import ObjectResult


def box_points(length: float, width: float, height: float, yaw: float, center, count: int = 4000) -> np.ndarray:
    rng = np.random.default_rng(0)
    local = rng.uniform(-0.5, 0.5, size=(count, 3)) * [length, width, height] + [0, 0, height / 2]
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + center


def test_a_rotated_box_gives_its_long_axis_width_and_top():
    yaw = np.radians(30)
    candidate = grasp_candidate(5, box_points(0.12, 0.04, 0.06, yaw, [0.1, -0.05, 0.0]))
    assert abs(abs(candidate.principal_axis @ [np.cos(yaw), np.sin(yaw), 0]) - 1) < 1e-3
    assert candidate.closing_axis @ candidate.principal_axis == pytest.approx(0, abs=1e-12)
    assert candidate.width == pytest.approx(0.04, abs=2e-3)
    assert candidate.top_z == pytest.approx(0.06, abs=1e-3)
    np.testing.assert_allclose(candidate.centroid, [0.1, -0.05, 0.03], atol=2e-3)


def test_candidates_come_per_object_id_from_the_published_cloud():
    def result(track_id, points):
        n = len(points)
        return ObjectResult(track_id, 0, points.astype(np.float32), np.zeros((n, 3), np.uint8), np.ones(n, np.float32), {},
                            points.mean(0), points.mean(0), np.ones(3), np.eye(3), 1.0, ())

    objects = (result(3, box_points(0.1, 0.02, 0.05, 0.0, [0, 0, 0], 500)), result(7, box_points(0.05, 0.05, 0.05, 0.0, [0.2, 0, 0], 300)))
    cloud = messages.decode_point_cloud(messages.deserialize(messages.serialize(messages.point_cloud(objects, 1, "world")), messages.POINT_CLOUD2))
    candidates = grasp_candidates(cloud)
    assert [(c.track_id, c.num_points) for c in candidates] == [(3, 500), (7, 300)]
    assert candidates[0].width == pytest.approx(0.02, abs=2e-3)
