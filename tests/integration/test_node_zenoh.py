"""End to end over Zenoh, checked by an independent rmw_zenoh implementation in another process.

The node (in this process) listens on a loopback endpoint; the simulated rig publishes its
camera images from a second Zenoh session; `zenoh_sdk_listener.py` subscribes with the
`zenoh-ros2-sdk` package, which derives key expressions and RIHS01 hashes itself. Sessions use
explicit loopback endpoints and no multicast scouting.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("zenoh")
pytest.importorskip("zenoh_ros2_sdk")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: node_support
import node_support  # noqa: E402

from slotlifter_node import messages  # noqa: E402
from slotlifter_node.node.runner import FrameSetPublisher, NodeRunner  # noqa: E402
from slotlifter_node.transport.zenoh import ZenohTransport, parse_attachment  # noqa: E402

LISTENER = Path(__file__).with_name("zenoh_sdk_listener.py")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    port = node_support.free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    frame_sets, live = node_support.live_frame_sets(5, seed=2)
    params = node_support.node_params(inference_queue_length=8)
    recording = node_support.RecordingPipeline(node_support.tiny_pipeline(live.rig))
    node_transport = ZenohTransport("slotlifter_node", domain_id=0, listen=(endpoint,))
    node = NodeRunner(params, live.rig, recording, node_transport)
    out = tmp_path_factory.mktemp("zenoh") / "seen.json"
    listener = subprocess.Popen([sys.executable, str(LISTENER), str(port), str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    rig_transport = ZenohTransport("sim_rig", domain_id=0, listen=(), connect=(endpoint,))
    own_attachments = []
    try:
        assert listener.stdout.readline().strip() == "READY"
        node.start()
        publisher = FrameSetPublisher(rig_transport, params, live.rig.cameras)
        assert rig_transport.wait_for_subscriber(params.image_topic.format(camera="cam3"), messages.IMAGE, 30)
        node_transport.session.declare_subscriber(node_transport.key_expr(params.cloud_topic, messages.POINT_CLOUD2),
                                                  lambda sample: own_attachments.append(parse_attachment(sample.attachment.to_bytes())))
        for frame_set in frame_sets:
            publisher.publish(frame_set)
            time.sleep(0.2)
        assert node.core.wait_idle(120)
        time.sleep(1.0)  # let the last messages cross to the listener
        listener.stdin.close()
        assert listener.wait(60) == 0
    finally:
        node.stop()
        if listener.poll() is None:
            listener.kill()
        rig_transport.close()
        node_transport.close()
    return frame_sets, recording, json.loads(out.read_text()), node.core.diagnostics(), node_transport, own_attachments


def test_every_frame_set_reaches_the_independent_subscriber(run):
    frame_sets, recording, seen, diagnostics, _, _ = run
    assert diagnostics.frame_sets_in == len(frame_sets) and diagnostics.dropped == 0
    assert len(seen["objects"]) == len(seen["clouds"]) == len(seen["labels"]) == len(frame_sets)
    assert sorted(o["sequence"] for o in seen["objects"]) == sorted(recording.results)


def test_stamps_frame_ids_and_points_survive_the_wire(run):
    frame_sets, recording, seen, _, _, _ = run
    by_stamp = {result.stamp_ns: result for result in recording.results.values()}
    for cloud in seen["clouds"]:
        produced = by_stamp[cloud["stamp"]]
        assert cloud["frame_id"] == "world" and cloud["point_step"] == 24
        expected = np.concatenate([obj.points for obj in produced.objects]) if produced.objects else np.zeros((0, 3))
        node_support.assert_same_points(np.asarray(cloud["points"], dtype=np.float32).reshape(-1, 3), expected)
        assert cloud["ids"] == [obj.track_id for obj in produced.objects for _ in range(len(obj.points))]
    assert {label["frame_id"] for label in seen["labels"]} == {"cam0"} and seen["labels"][0]["encoding"] == "16UC1"


def test_key_expressions_hashes_and_liveliness_match_rmw_zenoh(run):
    _, _, seen, _, node_transport, _ = run
    for topic, typename in (("slotlifter/cloud", messages.POINT_CLOUD2), ("slotlifter/objects", messages.SLOT_OBJECT_ARRAY)):
        assert seen["keyexprs"]["/" + topic] == node_transport.key_expr(topic, typename)
    assert seen["keyexprs"]["/slotlifter/cloud"].startswith("0/slotlifter/cloud/sensor_msgs::msg::dds_::PointCloud2_/RIHS01_")
    topics = dict((name, types) for name, types in seen["topics"])
    assert topics["/slotlifter/objects"] == ["slotlifter_msgs/msg/SlotObjectArray"]
    assert topics["/cam0/image_raw"] == ["sensor_msgs/msg/Image"]
    assert "/diagnostics" in topics and "/slotlifter/detections" in topics


def test_attachments_carry_sequence_numbers_stamps_and_a_gid(run):
    _, _, seen, _, _, own = run
    attachments = seen["attachments"]
    assert [a["sequence"] for a in attachments] == list(range(1, len(attachments) + 1))
    assert len({a["gid"] for a in attachments}) == 1 and len(bytes.fromhex(attachments[0]["gid"])) == 16
    assert all(abs(a["timestamp_ns"] - time.time_ns()) < 600e9 for a in attachments)
    assert [(s, g.hex()) for s, _, g in own] == [(a["sequence"], a["gid"]) for a in attachments]
