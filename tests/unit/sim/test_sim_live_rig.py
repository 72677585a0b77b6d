"""The live simulated rig: frame sets with jittered stamps, scripted scene changes, truth apart."""

from __future__ import annotations

from itertools import islice
from pathlib import Path

import numpy as np
import pytest

from slotlifter_node.frames import FrameSet
from slotlifter_node.geometry.rig import load_rig
from slotlifter_sim.live import LiveRigConfig, LiveSimRig

RIG = Path(__file__).resolve().parents[3] / "calibration" / "rigs" / "sim-tabletop-4cam.yaml"


@pytest.fixture(scope="module")
def stream():
    config = LiveRigConfig(rate_hz=10.0, stamp_jitter_s=0.004, width=48, realtime=False, seed=3)
    live = LiveSimRig(load_rig(RIG), config)
    frame_sets = list(islice(live, 7))
    return live, config, frame_sets


def test_frame_sets_are_synchronised_with_jittered_stamps(stream):
    live, config, frame_sets = stream
    assert all(isinstance(fs, FrameSet) for fs in frame_sets)
    assert [fs.sequence for fs in frame_sets] == list(range(7))
    assert set(np.diff([fs.stamp_ns for fs in frame_sets])) == {100_000_000}
    offsets = []
    for fs in frame_sets:
        assert fs.missing_cameras == () and fs.expected_cameras == ("cam0", "cam1", "cam2", "cam3")
        for frame in fs.frames.values():
            assert frame.image.shape == (48, 48, 3) and frame.depth.shape == (48, 48)
            offsets.append(frame.stamp_ns - fs.stamp_ns)
    assert np.max(np.abs(offsets)) <= 4_000_000 and np.std(offsets) > 500_000


def test_scripted_changes_pick_move_add(stream):
    live, config, frame_sets = stream
    truths = [live.truth(fs.sequence) for fs in frame_sets]
    assert [t.change for t in truths] == [None, "pick", "move", "add", "pick", "move", "add"]
    for before, after in zip(truths, truths[1:]):
        ids_before, ids_after = {o.object_id for o in before.objects}, {o.object_id for o in after.objects}
        if after.change == "pick":
            assert ids_after == ids_before - {after.changed_object}
        elif after.change == "add":
            assert ids_after == ids_before | {after.changed_object} and after.changed_object > max(ids_before)
        else:
            assert ids_after == ids_before
            pose = lambda t: next(o.pose for o in t.objects if o.object_id == after.changed_object)  # noqa: E731
            assert not np.allclose(pose(before), pose(after))
    picked = truths[1].changed_object
    assert not any((image == picked).any() for image in truths[1].instance.values())
    added = truths[3].changed_object
    assert any((image == added).any() for image in truths[3].instance.values())


def test_only_recent_truth_is_kept():
    config = LiveRigConfig(width=16, realtime=False)
    live = LiveSimRig(load_rig(RIG), config, keep_truth=2)
    list(islice(live, 4))
    assert live.truth(3).sequence == 3 and live.truth(2).sequence == 2
    with pytest.raises(KeyError, match="no ground truth kept for frame set 1"):
        live.truth(1)
