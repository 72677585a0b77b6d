"""The approximate-time synchroniser: matches within slop, bounded queues, dead cameras."""

from __future__ import annotations

import numpy as np
import pytest

from slotlifter_node.frames import CameraFrame
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.node.sync import ApproximateTimeSync, SyncConfig

MS = 1_000_000
CAMERAS = tuple(Camera(f"cam{i}", 4, 4, np.diag([4.0, 4.0, 1.0]), np.eye(4)) for i in range(3))


def sync(**overrides) -> ApproximateTimeSync:
    values = dict(cameras=tuple(c.name for c in CAMERAS), slop_ns=10 * MS, queue_size=5, camera_timeout_ns=200 * MS,
                  min_cameras=2, frame_id="world")
    return ApproximateTimeSync(SyncConfig(**{**values, **overrides}))


def frame(camera_index: int, stamp_ms: float) -> CameraFrame:
    return CameraFrame(np.zeros((4, 4, 3), np.uint8), CAMERAS[camera_index], int(stamp_ms * MS))


def feed(synchroniser, arrivals):
    return [fs for camera, stamp in arrivals if (fs := synchroniser.add(frame(camera, stamp))) is not None]


def test_jittered_streams_in_any_arrival_order_give_one_frame_set_per_trigger():
    rng = np.random.default_rng(0)
    arrivals = [(c, 33.3 * k + rng.uniform(-3, 3)) for k in range(20) for c in range(3)]
    # shuffle only within a trigger's neighbourhood, as network delays do
    arrivals = sorted(arrivals, key=lambda a: a[1] + rng.uniform(0, 15))
    frame_sets = feed(sync(), arrivals)
    assert len(frame_sets) == 20
    for sequence, frame_set in enumerate(frame_sets):
        stamps = [f.stamp_ns for f in frame_set.frames.values()]
        assert list(frame_set.frames) == ["cam0", "cam1", "cam2"] and max(stamps) - min(stamps) <= 10 * MS
        assert frame_set.sequence == sequence and frame_set.stamp_ns == sum(stamps) // 3 and frame_set.frame_id == "world"


def test_images_further_apart_than_the_slop_never_match():
    assert feed(sync(), [(0, 0), (1, 11), (2, 22), (0, 40), (1, 51)]) == []


def test_the_nearest_image_is_chosen():
    frame_sets = feed(sync(), [(1, 95), (1, 100), (2, 98), (0, 101)])
    assert {name: f.stamp_ns // MS for name, f in frame_sets[0].frames.items()} == {"cam0": 101, "cam1": 100, "cam2": 98}


def test_a_dead_camera_is_reported_missing_after_the_timeout_and_not_waited_for():
    synchroniser = sync()
    arrivals = [(c, 50 * k) for k in range(10) for c in ((0, 1, 2) if k < 3 else (0, 1))]
    frame_sets = feed(synchroniser, arrivals)
    complete = [fs for fs in frame_sets if not fs.missing_cameras]
    partial = [fs for fs in frame_sets if fs.missing_cameras]
    assert len(complete) == 3 and all(fs.missing_cameras == ("cam2",) for fs in partial)
    # cam2's last image is at 100 ms; frame sets resume without it once 200 ms have passed
    assert min(fs.stamp_ns for fs in partial) == 350 * MS and len(partial) == 3
    assert synchroniser.alive_cameras() == ("cam0", "cam1")
    assert feed(synchroniser, [(2, 500), (0, 501), (1, 502)])[-1].missing_cameras == ()  # cam2 is back


def test_min_cameras_stops_frame_sets_when_too_few_are_alive():
    arrivals = [(c, 50 * k) for k in range(10) for c in ((0, 1, 2) if k < 3 else (0, 1))]
    assert len(feed(sync(min_cameras=3), arrivals)) == 3


def test_queues_are_bounded_and_overflow_is_counted():
    synchroniser = sync(queue_size=4)
    feed(synchroniser, [(0, 100 * k) for k in range(10)])
    assert synchroniser.unmatched_images == 6


def test_an_unknown_camera_is_refused_by_name():
    stranger = CameraFrame(np.zeros((4, 4, 3), np.uint8), Camera("cam9", 4, 4, np.eye(3), np.eye(4)), 0)
    with pytest.raises(ValueError, match="cam9"):
        sync().add(stranger)
