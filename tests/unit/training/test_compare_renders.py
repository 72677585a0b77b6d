"""tools/compare_renders.py: the figure row and the view argument, on hand-made arrays."""

import argparse

import numpy as np
import pytest

from tool_modules import load_tool  # tests/unit/training/

compare_renders = load_tool("compare_renders")


def test_a_row_shows_image_render_error_and_depth_side_by_side():
    image = np.zeros((2, 3, 3))
    render = np.zeros((2, 3, 3))
    render[0, 0] = 0.1  # squared error 0.01, x20 -> 0.2
    render[1, 2] = 1.0  # squared error 1, clipped at 1
    depth = np.array([[1.0, 2.0, 3.0], [0.5, 2.0, 9.0]])
    row = compare_renders.figure_row(image, render, depth, near=1.0, far=3.0, error_gain=20.0)
    assert row.shape == (2, 12, 3)
    np.testing.assert_allclose(row[:, 3:6], render)
    np.testing.assert_allclose(row[:, 6:9, 0], [[0.2, 0, 0], [0, 0, 1.0]])
    np.testing.assert_allclose(row[:, 9:12, 0], [[0.0, 0.5, 1.0], [0.0, 0.5, 1.0]])  # near black, far white, clipped


def test_views_are_scene_colon_view_and_anything_else_is_named():
    assert compare_renders.parse_view("9:3") == (9, 3)
    with pytest.raises(argparse.ArgumentTypeError, match="SCENE:VIEW"):
        compare_renders.parse_view("9-3")
