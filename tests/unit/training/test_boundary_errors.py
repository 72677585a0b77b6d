"""tools/boundary_errors.py on hand-made label images."""

import numpy as np

from tool_modules import load_tool  # tests/unit/training/

boundary_errors = load_tool("boundary_errors")


def _two_touching_objects() -> np.ndarray:
    instance = np.zeros((8, 10), np.uint8)
    instance[2:6, 1:5] = 1
    instance[2:6, 5:9] = 2  # shares the column boundary 4 | 5 with object 1
    return instance


def test_boundary_distance_is_zero_where_labels_meet_and_grows_inside():
    distance = boundary_errors.boundary_distance(_two_touching_objects())
    assert distance[3, 4] == 0 and distance[3, 5] == 0  # the two objects meet here
    assert distance[2, 2] == 0 and distance[1, 2] == 0  # object edge and the table pixel beside it
    assert distance[3, 3] == 1 and distance[3, 6] == 1  # one pixel in from the shared boundary
    assert distance[7, 0] >= 1  # the table's far corner


def test_band_score_counts_errors_and_the_oracle_fixes_the_band():
    instance = _two_touching_objects()
    predicted = np.where(instance == 2, 7, instance)  # slot 7 holds object 2, slot 1 object 1
    predicted[3, 5] = 1  # object 1 bleeds one pixel across the shared boundary
    predicted[0, 0] = 7  # a table pixel: not foreground, not counted
    score = boundary_errors.band_scores(instance, predicted, (1,))[1]
    # every object pixel touches the table or the other object except the inner 2x2 of each
    assert (score.band_px, score.foreground_px) == (24, 32)
    assert (score.wrong_in_band, score.wrong_outside) == (1, 0)
    assert score.oracle_fg_ari == 1.0
    inside = predicted.copy()
    inside[3, 6] = 1  # an error one pixel in: outside the 1 px band, inside the 2 px one
    by_width = boundary_errors.band_scores(instance, inside, (1, 2))
    assert (by_width[1].wrong_outside, by_width[2].wrong_outside) == (1, 0)
    assert by_width[1].oracle_fg_ari < 1.0
