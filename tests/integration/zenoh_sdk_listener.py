"""Subscriber process for test_node_zenoh.py, built on the independent `zenoh-ros2-sdk`.

It computes type hashes and key expressions with the SDK's own code from .msg text (ours from
msgs/msg, standard ones as rosbags ships them), subscribes like a ROS 2 rmw_zenoh node, parses
attachments with the SDK's parser, lists the topics through liveliness like `ros2 topic list`,
and writes what it saw as JSON when stdin closes.

    python zenoh_sdk_listener.py PORT OUT.json
"""

from __future__ import annotations

import json
import re
import shutil
import sys
import tempfile
import threading
from pathlib import Path

from rosbags.typesys import Stores, get_typestore

REPO = Path(__file__).resolve().parents[2]
CLOUD, OBJECTS, LABELS = "/slotlifter/cloud", "/slotlifter/objects", "/slotlifter/labels/cam0"
TYPES = {CLOUD: "sensor_msgs/msg/PointCloud2", OBJECTS: "slotlifter_msgs/msg/SlotObjectArray", LABELS: "sensor_msgs/msg/Image"}


def write_definitions(root: Path) -> None:
    """<root>/<pkg>/msg/<Type>.msg for the SDK's registry: ours verbatim, standard ones from rosbags."""
    ours = root / "slotlifter_msgs" / "msg"
    ours.mkdir(parents=True)
    for path in (REPO / "msgs" / "msg").glob("*.msg"):
        shutil.copy(path, ours / path.name)
    store = get_typestore(Stores.ROS2_JAZZY)
    for typename in ("sensor_msgs/msg/PointCloud2", "sensor_msgs/msg/Image", "geometry_msgs/msg/Pose", "geometry_msgs/msg/Vector3"):
        text = store.generate_msgdef(typename, ros_version=2)[0]
        parts = re.split(r"\n=+\nMSG: ", text)
        for name, body in [(typename, parts[0])] + [tuple(p.split("\n", 1)) if "\n" in p else (p, "") for p in parts[1:]]:
            package, *_, short = name.split("/")
            folder = root / package / "msg"
            folder.mkdir(parents=True, exist_ok=True)
            (folder / f"{short}.msg").write_text(body)


def main() -> None:
    port, out = int(sys.argv[1]), Path(sys.argv[2])
    root = Path(tempfile.mkdtemp())
    write_definitions(root)
    from zenoh_ros2_sdk import ROS2Subscriber, get_topic_names_and_types
    from zenoh_ros2_sdk.attachment import Attachment
    from zenoh_ros2_sdk.message_registry import get_registry
    from zenoh_ros2_sdk.session import ZenohSession

    get_registry(str(root))
    seen = {"clouds": [], "objects": [], "labels": [], "attachments": []}
    lock = threading.Lock()

    def on_cloud(message) -> None:
        import numpy as np

        raw = np.frombuffer(np.asarray(message.data).tobytes(), dtype=[("xyz", "<f4", 3), ("rgb", "<u4"), ("id", "<u4"), ("conf", "<f4")])
        with lock:
            seen["clouds"].append({"stamp": message.header.stamp.sec * 10**9 + message.header.stamp.nanosec,
                                   "frame_id": message.header.frame_id, "point_step": message.point_step,
                                   "points": raw["xyz"].tolist(), "ids": raw["id"].tolist()})

    def on_objects(message) -> None:
        with lock:
            seen["objects"].append({"stamp": message.header.stamp.sec * 10**9 + message.header.stamp.nanosec,
                                    "sequence": message.sequence, "objects": len(message.objects), "cameras": list(message.camera_names)})

    def on_labels(message) -> None:
        with lock:
            seen["labels"].append({"frame_id": message.header.frame_id, "encoding": message.encoding, "size": [message.width, message.height]})

    subscribers = [ROS2Subscriber(topic, TYPES[topic], callback, router_ip="127.0.0.1", router_port=port, domain_id=0)
                   for topic, callback in ((CLOUD, on_cloud), (OBJECTS, on_objects), (LABELS, on_labels))]
    session = ZenohSession.get_instance("127.0.0.1", port)

    def on_raw(sample) -> None:
        attachment = Attachment.from_bytes(sample.attachment.to_bytes())
        with lock:
            seen["attachments"].append({"sequence": attachment.sequence_id, "timestamp_ns": attachment.timestamp_ns, "gid": attachment.gid.hex()})

    raw = session.session.declare_subscriber(subscribers[0].keyexpr, on_raw)
    print("READY", flush=True)
    sys.stdin.read()  # the test closes stdin when it is done publishing
    seen["topics"] = get_topic_names_and_types(domain_id=0, router_ip="127.0.0.1", router_port=port, timeout=2.0)
    seen["keyexprs"] = {topic: subscriber.keyexpr for topic, subscriber in zip((CLOUD, OBJECTS, LABELS), subscribers)}
    out.write_text(json.dumps(seen))
    raw.undeclare()
    for subscriber in subscribers:
        subscriber.close()
    session.close()


if __name__ == "__main__":
    main()
