"""Track ids over time: Hungarian matching on voxel overlap and centroid distance."""

from __future__ import annotations

import numpy as np
import pytest

from slotlifter_node.perception.tracking import Detection, Tracker, TrackingConfig


def blob(center, radius=0.03, seed=0) -> Detection:
    rng = np.random.default_rng(seed)
    return Detection(np.asarray(center) + rng.normal(scale=radius / 2, size=(300, 3)))


A, B, C = (0.0, 0.0, 0.05), (0.2, 0.0, 0.05), (0.0, 0.2, 0.05)
SECOND = 1_000_000_000


def test_ids_start_at_one_and_stay_when_nothing_moves_in_any_order():
    tracker = Tracker()
    first = tracker.update([blob(A), blob(B), blob(C)], 0, 0)
    assert first == (1, 2, 3)
    assert tracker.update([blob(C, seed=1), blob(A, seed=1), blob(B, seed=1)], 1, SECOND // 10) == (3, 1, 2)


def test_a_small_move_keeps_the_id_a_new_object_gets_a_new_one():
    tracker = Tracker()
    tracker.update([blob(A), blob(B)], 0, 0)
    moved_a = blob((0.03, 0.0, 0.05), seed=2)
    assert tracker.update([blob(B, seed=2), moved_a, blob(C)], 1, SECOND // 10) == (2, 1, 3)


def test_far_detections_never_match():
    tracker = Tracker()
    tracker.update([blob(A)], 0, 0)
    assert tracker.update([blob(B)], 1, SECOND // 10) == (2,)


@pytest.mark.parametrize("gap_sets, gap_s, same_id", [(3, 0.3, True), (12, 1.2, False), (2, 6.0, False)])
def test_tracks_retire_after_the_frame_set_or_time_timeout(gap_sets, gap_s, same_id):
    tracker = Tracker(TrackingConfig(retire_after_frame_sets=10, retire_after_s=5.0))
    tracker.update([blob(A)], 0, 0)
    (track_id,) = tracker.update([blob(A, seed=3)], gap_sets, int(gap_s * SECOND))
    assert (track_id == 1) == same_id


def test_a_picked_object_retires_while_the_others_keep_their_ids():
    tracker = Tracker(TrackingConfig(retire_after_frame_sets=2))
    tracker.update([blob(A), blob(B)], 0, 0)
    for sequence in range(1, 5):
        assert tracker.update([blob(B, seed=sequence)], sequence, sequence * SECOND // 10) == (2,)
    assert tracker.live_track_ids == (2,)


def test_config_is_checked():
    with pytest.raises(ValueError, match="max_centroid_distance"):
        TrackingConfig(max_centroid_distance=0.0)
