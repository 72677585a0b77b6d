"""A 30 Hz burst for 10 s against a pipeline slower than the cameras.

What must hold: memory stays bounded (frame sets are dropped, not hoarded), latency stays
bounded by the queue length times the inference time, and every frame set is either answered
or counted as dropped. The frames come from the live simulated rig: ten distinct frame sets
are rendered first and replayed with fresh stamps and fresh image buffers (as a driver hands
over new buffers), because rendering 300 live frame sets would take longer than the burst.
"""

from __future__ import annotations

import dataclasses
import sys
import time
import tracemalloc
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: node_support
import node_support  # noqa: E402

from slotlifter_node.frames import CameraFrame  # noqa: E402
from slotlifter_node.node.runner import FrameSetPublisher, NodeRunner  # noqa: E402
from slotlifter_node.transport.base import InProcessTransport  # noqa: E402

RATE_HZ, SECONDS, QUEUE_LENGTH, INFERENCE_S, WIDTH = 30.0, 10.0, 2, 0.5, 160


@pytest.mark.slow
def test_a_30hz_burst_keeps_memory_and_latency_bounded():
    from slotlifter_sim.live import LiveRigConfig, LiveSimRig

    live = LiveSimRig(node_support.sim_rig(), LiveRigConfig(rate_hz=RATE_HZ, width=WIDTH, realtime=False, with_depth=False))
    rendered = [frame_set for frame_set, _ in zip(live, range(10))]
    params = node_support.node_params(inference_queue_length=QUEUE_LENGTH)
    bus = InProcessTransport()
    slow = node_support.SlowPipeline(node_support.tiny_pipeline(live.rig), INFERENCE_S)
    node = NodeRunner(params, live.rig, slow, bus)
    publisher = FrameSetPublisher(bus, params, live.rig.cameras)
    node.start()
    count = int(RATE_HZ * SECONDS)
    queue_lengths = []
    tracemalloc.start()
    baseline, _ = tracemalloc.get_traced_memory()
    start_ns, start = time.time_ns(), time.monotonic()
    for index in range(count):
        time.sleep(max(0.0, start + index / RATE_HZ - time.monotonic()))
        source = rendered[index % len(rendered)]
        offset = start_ns + int(index * 1e9 / RATE_HZ) - source.stamp_ns
        frames = {name: CameraFrame(frame.image.copy(), frame.camera, frame.stamp_ns + offset) for name, frame in source.frames.items()}
        publisher.publish(dataclasses.replace(source, frames=frames, stamp_ns=source.stamp_ns + offset, sequence=index))
        queue_lengths.append(node.core.diagnostics().queue_length)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    burst_s = time.monotonic() - start
    assert node.core.wait_idle(60)
    node.stop()
    diagnostics = node.core.diagnostics()

    frame_set_bytes = sum(frame.image.nbytes for frame in rendered[0].frames.values())
    print(f"\nburst {count} frame sets in {burst_s:.1f} s, {diagnostics.results_out} results, {diagnostics.dropped} dropped, "
          f"peak +{(peak - baseline) / 1e6:.1f} MB (all frame sets: {count * frame_set_bytes / 1e6:.0f} MB), "
          f"latency max {diagnostics.latency_max_s:.2f} s, inference max {max(slow.durations):.2f} s")
    assert diagnostics.frame_sets_in == count
    assert diagnostics.results_out + diagnostics.dropped == count and diagnostics.failed == 0
    assert diagnostics.dropped >= count - (burst_s / INFERENCE_S + QUEUE_LENGTH + 2)
    assert max(queue_lengths) <= QUEUE_LENGTH
    assert peak - baseline < 0.25 * count * frame_set_bytes, "frame sets are being hoarded instead of dropped"
    # a result waits at most for the frame set in inference plus the full queue ahead of it
    assert diagnostics.latency_max_s <= (QUEUE_LENGTH + 1) * max(slow.durations) + 0.5
