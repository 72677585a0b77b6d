"""NodeCore: drop-oldest back-pressure, exact accounting, stamps, a subscriber that never blocks."""

from __future__ import annotations

import dataclasses
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # tests/: node_support
import node_support  # noqa: E402

from slotlifter_node.frames import CameraFrame, FrameSet  # noqa: E402
from slotlifter_node.node.core import DropOldestQueue, NodeCore  # noqa: E402


@pytest.fixture(scope="module")
def live():
    frame_sets, rig = node_support.live_frame_sets(6)
    return frame_sets, rig.rig


@pytest.fixture(scope="module")
def pipeline(live):
    return node_support.tiny_pipeline(live[1])


class Collector:
    def __init__(self) -> None:
        self.results = []
        self.lock = threading.Lock()

    def __call__(self, result) -> None:
        with self.lock:
            self.results.append(result)


def make_core(rig, pipeline, collector, **overrides) -> NodeCore:
    params = node_support.node_params(**overrides)
    return NodeCore(params, rig.cameras, rig.frame_id, pipeline, collector)


def feed_images(core: NodeCore, frame_set: FrameSet) -> None:
    for name, frame in frame_set.frames.items():
        core.on_image(name, frame.image, frame.stamp_ns)


def test_drop_oldest_queue():
    queue = DropOldestQueue(2)
    assert queue.put("a") is None and queue.put("b") is None
    assert queue.put("c") == "a" and len(queue) == 2
    assert queue.get() == "b"
    assert queue.close() == ["c"] and queue.get() is None


def test_every_frame_set_gives_one_result_or_one_counted_drop_with_its_stamp(live, pipeline):
    frame_sets, rig = live
    collector = Collector()
    core = make_core(rig, node_support.SlowPipeline(pipeline, 0.4), collector, inference_queue_length=2)
    core.start()
    for frame_set in frame_sets:
        feed_images(core, frame_set)
    assert core.wait_idle(120)
    core.stop()
    diagnostics = core.diagnostics()
    assert diagnostics.frame_sets_in == len(frame_sets)
    assert len(collector.results) + diagnostics.dropped == len(frame_sets) and diagnostics.dropped > 0
    by_sequence = {fs.sequence: fs for fs in frame_sets}
    for result in collector.results:
        source = by_sequence[result.sequence]  # the synchroniser numbers frame sets like the live rig: 0, 1, ...
        stamps = [frame.stamp_ns for frame in source.frames.values()]
        assert result.stamp_ns == sum(stamps) // len(stamps)  # the frame set's stamp, not the time of inference
        assert result.frame_id == rig.frame_id == "world"
    assert collector.results[-1].sequence == frame_sets[-1].sequence  # the newest frame set is never the one dropped
    assert len({r.sequence for r in collector.results}) == len(collector.results)


def test_the_subscriber_never_waits_for_inference(live, pipeline):
    frame_sets, rig = live
    core = make_core(rig, node_support.SlowPipeline(pipeline, 2.0), Collector(), inference_queue_length=1)
    core.start()
    start = time.monotonic()
    for frame_set in frame_sets:
        feed_images(core, frame_set)
    elapsed = time.monotonic() - start
    core.stop()
    assert elapsed < 1.0, f"feeding {len(frame_sets)} frame sets took {elapsed:.2f} s: the subscriber blocked"
    diagnostics = core.diagnostics()
    assert diagnostics.results_out + diagnostics.dropped == len(frame_sets)


def test_a_bad_frame_set_is_counted_as_failed_and_the_node_carries_on(live, pipeline):
    frame_sets, rig = live
    collector = Collector()
    core = make_core(rig, pipeline, collector)
    good = frame_sets[0]
    name, frame = next(iter(good.frames.items()))
    bad_image = np.zeros((*frame.image.shape[:2], 4), np.uint8)  # four channels: no camera delivers that
    bad = dataclasses.replace(good, frames={**good.frames, name: CameraFrame(bad_image, frame.camera, frame.stamp_ns)}, sequence=100)
    core.start()
    core.submit(bad)
    assert core.wait_idle(60)
    core.submit(dataclasses.replace(good, sequence=101))
    assert core.wait_idle(60)
    core.stop()
    diagnostics = core.diagnostics()
    assert (diagnostics.failed, diagnostics.results_out) == (1, 1)
    assert name in diagnostics.last_error and "100" in diagnostics.last_error
    assert [r.sequence for r in collector.results] == [101]


def test_a_silent_camera_shows_in_results_and_diagnostics(live, pipeline):
    frame_sets, rig = live
    collector = Collector()
    core = make_core(rig, pipeline, collector, camera_timeout_s=0.05)
    core.start()
    for frame_set in frame_sets[:4]:
        for name, frame in frame_set.frames.items():
            if name != "cam3" or frame_set.sequence == 0:
                core.on_image(name, frame.image, frame.stamp_ns)
    assert core.wait_idle(120)
    core.stop()
    assert core.diagnostics().missing_cameras == ("cam3",)
    assert collector.results and collector.results[-1].missing_cameras == ("cam3",)
