"""Camera-driver process for test_ros2_node.py: the live simulated rig published over ROS 2.

    python ros2_sim_cameras.py PARAMS.yaml COUNT RATE_HZ

Waits until every image topic has a subscriber, publishes COUNT frame sets (Image + CameraInfo
per camera) at RATE_HZ, prints each frame set's camera stamps as one JSON line, and exits.
"""

from __future__ import annotations

import itertools
import json
import sys
import time
from pathlib import Path

import rclpy

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: node_support
import node_support  # noqa: E402

from slotlifter_node.node.params import NodeParams  # noqa: E402
from slotlifter_node.node.runner import FrameSetPublisher  # noqa: E402
from slotlifter_node.transport.ros2 import Ros2Transport  # noqa: E402
from slotlifter_sim.live import LiveRigConfig, LiveSimRig  # noqa: E402


def main() -> int:
    params_file, count, rate_hz = Path(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    params = NodeParams.from_yaml(params_file)
    rclpy.init()
    node = rclpy.create_node("slotlifter_sim_rig")
    live = LiveSimRig(node_support.sim_rig(), LiveRigConfig(rate_hz=rate_hz, width=node_support.IMAGE_WIDTH, with_depth=False))
    publisher = FrameSetPublisher(Ros2Transport(node), params, live.rig.cameras)
    topics = [params.image_topic.format(camera=name) for name in live.rig.camera_names]
    deadline = time.monotonic() + 60
    while any(node.count_subscribers(topic) == 0 for topic in topics):
        if time.monotonic() > deadline:
            print("no subscriber for the images within 60 s", file=sys.stderr)
            return 1
        time.sleep(0.2)
    time.sleep(1.0)  # discovery of the reverse direction (reliable readers) settles
    for frame_set in itertools.islice(live, count):
        publisher.publish(frame_set)
        print(json.dumps({name: frame.stamp_ns for name, frame in frame_set.frames.items()}), flush=True)
    time.sleep(1.0)  # let reliable writers deliver before the process goes
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
