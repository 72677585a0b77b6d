"""The workspace box: metric <-> model units and the inside test."""

import numpy as np

from slotlifter_node.geometry.scene_box import SceneBox


def test_points_round_trip_and_the_box_maps_to_the_unit_cube():
    box = SceneBox(center=(0.1, -0.2, 0.3), half_extent=0.5)
    points = np.array([[0.1, -0.2, 0.3], [0.6, -0.2, 0.3], [-0.4, 0.3, -0.2]])
    model = box.points_to_model(points)
    assert np.allclose(model, [[0, 0, 0], [1, 0, 0], [-1, 1, -1]])
    assert np.allclose(box.points_to_world(model), points)


def test_contains_is_true_inside_and_on_the_faces_only():
    box = SceneBox(center=(0.0, 0.0, 0.25), half_extent=0.5)
    points = np.array([[0.0, 0.0, 0.25], [0.5, -0.5, 0.75], [0.51, 0.0, 0.25], [0.0, 0.0, -0.26]])
    assert list(box.contains(points)) == [True, True, False, False]
