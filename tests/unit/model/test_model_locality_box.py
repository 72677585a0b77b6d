"""The locality box, with and without the tabletop floor."""

import torch

from slotlifter_node.types import LocalityBox


def test_cube_box_marks_points_beyond_the_half_extent():
    points = torch.tensor([[0.0, 0.0, 0.0], [0.9, -0.9, 0.9], [1.1, 0.0, 0.0], [0.0, 0.0, -1.5]])
    assert LocalityBox(1.0).outside(points).tolist() == [False, False, True, True]


def test_floor_puts_everything_below_it_outside():
    points = torch.tensor([[0.0, 0.0, -0.2], [0.0, 0.0, -0.4], [0.5, 0.5, 0.3]])
    assert LocalityBox(1.0, floor=-0.35).outside(points).tolist() == [False, True, False]
