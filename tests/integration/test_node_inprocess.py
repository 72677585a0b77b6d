"""End to end over the in-process transport: live simulated rig -> node -> subscribers.

Every message crosses CDR (the in-process transport serialises), so these are the bytes a
ROS 2 or Zenoh subscriber gets.
"""

from __future__ import annotations

import sys
import threading
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: node_support
import node_support  # noqa: E402

from slotlifter_node import messages  # noqa: E402
from slotlifter_node.examples.grasp_client import GraspClient  # noqa: E402
from slotlifter_node.node.runner import FrameSetPublisher, NodeRunner  # noqa: E402
from slotlifter_node.transport.base import InProcessTransport, QosSettings  # noqa: E402


class Inbox:
    def __init__(self, bus: InProcessTransport, topic: str, typename: str) -> None:
        self.messages: list = []
        self._lock = threading.Lock()
        bus.subscribe(topic, typename, QosSettings(), self._add)

    def _add(self, message) -> None:
        with self._lock:
            self.messages.append(message)


@pytest.fixture(scope="module")
def run():
    frame_sets, live = node_support.live_frame_sets(6, seed=1)
    rig = live.rig
    params = node_support.node_params(inference_queue_length=1)
    bus = InProcessTransport()
    recording = node_support.RecordingPipeline(node_support.SlowPipeline(node_support.tiny_pipeline(rig), 0.3))
    node = NodeRunner(params, rig, recording, bus)
    inboxes = {
        "objects": Inbox(bus, params.objects_topic, messages.SLOT_OBJECT_ARRAY),
        "cloud": Inbox(bus, params.cloud_topic, messages.POINT_CLOUD2),
        "detections": Inbox(bus, params.detections_topic, messages.DETECTION3D_ARRAY),
        "markers": Inbox(bus, params.markers_topic, messages.MARKER_ARRAY),
        "diagnostics": Inbox(bus, params.diagnostics_topic, messages.DIAGNOSTIC_ARRAY),
        **{f"labels/{c.name}": Inbox(bus, params.labels_topic.format(camera=c.name), messages.IMAGE) for c in rig.cameras},
    }
    grasps = []
    GraspClient(bus, params.cloud_topic, on_grasps=lambda stamp, candidates: grasps.append((stamp, candidates)))
    node.start()
    publisher = FrameSetPublisher(bus, params, rig.cameras)
    for frame_set in frame_sets:
        publisher.publish(frame_set)
    assert node.core.wait_idle(120)
    node.publish_diagnostics()
    node.stop()
    return frame_sets, recording, inboxes, grasps, node.core.diagnostics()


def test_every_frame_set_yields_one_result_or_one_counted_drop(run):
    frame_sets, recording, inboxes, _, diagnostics = run
    assert diagnostics.frame_sets_in == len(frame_sets)
    results = [messages.decode_slot_object_array(m) for m in inboxes["objects"].messages]
    assert len(results) + diagnostics.dropped == len(frame_sets)
    assert sorted(r.sequence for r in results) == sorted(recording.results)
    for topic in ("cloud", "detections", "markers", "labels/cam0"):
        assert len(inboxes[topic].messages) == len(results), topic


def test_stamps_and_frame_ids_propagate(run):
    frame_sets, _, inboxes, _, _ = run
    published = {fs.sequence: sum(f.stamp_ns for f in fs.frames.values()) // len(fs.frames) for fs in frame_sets}
    results = [messages.decode_slot_object_array(m) for m in inboxes["objects"].messages]
    for result, cloud in zip(results, inboxes["cloud"].messages, strict=True):
        assert result.stamp_ns == published[result.sequence] == messages.stamp_ns(cloud.header)
        assert result.frame_id == cloud.header.frame_id == "world"
    for camera in ("cam0", "cam1", "cam2", "cam3"):
        labels = inboxes[f"labels/{camera}"].messages
        assert [label.header.frame_id for label in labels] == [camera] * len(results)  # the camera's optical frame
        assert [messages.stamp_ns(label.header) for label in labels] == [r.stamp_ns for r in results]
        assert (labels[0].width, labels[0].height) == (node_support.IMAGE_WIDTH, node_support.IMAGE_WIDTH)


def test_point_cloud_bytes_decode_back_to_the_pipelines_points(run):
    _, recording, inboxes, _, _ = run
    results = [messages.decode_slot_object_array(m) for m in inboxes["objects"].messages]
    for result, cloud_message in zip(results, inboxes["cloud"].messages):
        produced = recording.results[result.sequence]
        cloud = messages.decode_point_cloud(cloud_message)
        assert len(cloud.points) == sum(len(obj.points) for obj in produced.objects)
        for obj in produced.objects:
            node_support.assert_same_points(cloud.of_object(obj.track_id).points, obj.points)
            np.testing.assert_array_equal(cloud.of_object(obj.track_id).colors, obj.colors)
        for sent, original in zip(result.objects, produced.objects, strict=True):
            node_support.assert_same_points(sent.points, original.points)


def test_the_grasp_client_gets_one_candidate_per_object(run):
    _, _, inboxes, grasps, _ = run
    results = [messages.decode_slot_object_array(m) for m in inboxes["objects"].messages]
    assert [stamp for stamp, _ in grasps] == [r.stamp_ns for r in results]
    for (_, candidates), result in zip(grasps, results):
        assert [c.track_id for c in candidates] == sorted(obj.track_id for obj in result.objects)
        for candidate in candidates:
            assert candidate.width >= 0 and abs(np.linalg.norm(candidate.closing_axis) - 1) < 1e-9


def test_diagnostics_report_the_counts(run):
    frame_sets, _, inboxes, _, diagnostics = run
    status = inboxes["diagnostics"].messages[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert int(values["frame_sets_in"]) == len(frame_sets)
    assert int(values["results_out"]) + int(values["dropped"]) == len(frame_sets)
    assert status.name == "slotlifter_node: perception"


def test_depth_images_go_with_the_colour_images_of_their_stamp():
    frame_sets, live = node_support.live_frame_sets(2, seed=2, with_depth=True)
    params = node_support.node_params(depth_topic="{camera}/depth/image_rect")
    bus = InProcessTransport()
    recording = node_support.RecordingPipeline(node_support.tiny_pipeline(live.rig))
    node = NodeRunner(params, live.rig, recording, bus)
    node.start()
    publisher = FrameSetPublisher(bus, params, live.rig.cameras)
    for frame_set in frame_sets:
        publisher.publish(frame_set)
    assert node.core.wait_idle(120)
    node.stop()
    assert sorted(recording.inputs) == [fs.sequence for fs in frame_sets]
    for sent in frame_sets:
        received = recording.inputs[sent.sequence]
        for name, frame in sent.frames.items():
            np.testing.assert_array_equal(received.frames[name].depth, frame.depth)  # 32FC1: exact, NaN where no surface
