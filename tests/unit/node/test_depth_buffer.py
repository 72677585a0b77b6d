"""Pairing each camera's depth image with the colour image of the same stamp (node runner, replay)."""

import numpy as np

from slotlifter_node.node.sync import DepthBuffer


def test_a_colour_image_takes_the_depth_of_its_stamp_and_drops_older_ones():
    buffer = DepthBuffer(size=4, slop_ns=10)
    for stamp in (100, 200, 300):
        buffer.add(np.full((2, 2), stamp, np.float32), stamp)
    assert buffer.take(205)[0, 0] == 200
    assert buffer.take(105) is None  # dropped: older than the one just taken
    assert buffer.take(300)[0, 0] == 300
    assert buffer.take(300) is None  # each depth image goes with one colour image


def test_no_depth_within_the_slop_means_none_and_keeps_the_buffer():
    buffer = DepthBuffer(size=2, slop_ns=10)
    buffer.add(np.zeros((2, 2), np.float32), 100)
    assert buffer.take(150) is None
    assert buffer.take(95) is not None


def test_the_buffer_keeps_only_the_newest_depth_images():
    buffer = DepthBuffer(size=2, slop_ns=0)
    for stamp in (1, 2, 3):
        buffer.add(np.zeros((1, 1), np.float32), stamp)
    assert buffer.take(1) is None and buffer.take(2) is not None
