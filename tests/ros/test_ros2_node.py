"""The ROS 2 lifecycle node over real DDS: three processes on loopback.

A camera-driver process publishes the live simulated rig, the node runs as
`python -m slotlifter_node.transport.ros2 --autostart` with a params file, and this process
subscribes to the results and diagnostics. Needs rclpy (the ROS 2 virtual environment);
skipped cleanly without it. Fast DDS is confined to loopback (fastdds_loopback.xml).
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytestmark = pytest.mark.ros2

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: node_support
import node_support  # noqa: E402

from slotlifter_node import messages  # noqa: E402
from slotlifter_node.node.params import NodeParams  # noqa: E402
from slotlifter_node.transport.base import QosSettings  # noqa: E402
from slotlifter_node.transport.ros2 import Ros2Transport  # noqa: E402

HERE = Path(__file__).resolve().parent
FRAME_SETS, RATE_HZ = 6, 2.0


@pytest.fixture(scope="module")
def ros_env():
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(1, 200)), RMW_IMPLEMENTATION="rmw_fastrtps_cpp",
               FASTRTPS_DEFAULT_PROFILES_FILE=str(HERE / "fastdds_loopback.xml"), FASTDDS_DEFAULT_PROFILES_FILE=str(HERE / "fastdds_loopback.xml"),
               PYTHONUNBUFFERED="1")
    os.environ.update({key: env[key] for key in ("ROS_DOMAIN_ID", "RMW_IMPLEMENTATION", "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")})
    return env


def params_file(path: Path, **overrides) -> Path:
    lines = ["/**:", "  ros__parameters:"] + [f"    {key}: {json.dumps(value)}" for key, value in overrides.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def stop_node(node: subprocess.Popen, timeout_s: float) -> str:
    """SIGTERM and the node's output; a node that does not stop fails the test with its threads' stacks."""
    node.terminate()
    try:
        return node.communicate(timeout=timeout_s)[0]
    except subprocess.TimeoutExpired:
        node.send_signal(signal.SIGUSR1)  # the node's faulthandler prints every thread's stack
        time.sleep(2.0)
        node.kill()
        output = node.communicate()[0]
        pytest.fail(f"the node did not exit within {timeout_s:.0f} s of SIGTERM; its output and stacks:\n{output[-6000:]}")


def start_node(env, params: Path, *extra: str) -> subprocess.Popen:
    command = [sys.executable, "-m", "slotlifter_node.transport.ros2", *extra, "--ros-args", "--params-file", str(params)]
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


class Listener:
    """This process's side: an rclpy node subscribed to the node's outputs."""

    def __init__(self, params: NodeParams) -> None:
        rclpy.init()
        self.node = rclpy.create_node("slotlifter_test_listener")
        transport = Ros2Transport(self.node)
        self.inbox = {"cloud": [], "labels": [], "markers": [], "diagnostics": []}
        self.lock = threading.Lock()
        for key, topic, typename in (("cloud", params.cloud_topic, messages.POINT_CLOUD2),
                                     ("labels", params.labels_topic.format(camera="cam0"), messages.IMAGE),
                                     ("markers", params.markers_topic, messages.MARKER_ARRAY),
                                     ("diagnostics", params.diagnostics_topic, messages.DIAGNOSTIC_ARRAY)):
            transport.subscribe(topic, typename, QosSettings(), self._keep(key))
        self.executor = rclpy.executors.SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _keep(self, key):
        def keep(message) -> None:
            with self.lock:
                self.inbox[key].append(message)
        return keep

    def last_diagnostics(self) -> dict:
        with self.lock:
            if not self.inbox["diagnostics"]:
                return {}
            return {kv.key: kv.value for kv in self.inbox["diagnostics"][-1].status[0].values}

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown()


@pytest.fixture(scope="module")
def run(ros_env, tmp_path_factory):
    folder = tmp_path_factory.mktemp("ros2")
    checkpoint = node_support.write_tiny_checkpoint(folder / "tiny.pt")
    overrides = dict(rig_file=str(node_support.RIG_FILE), checkpoint=str(checkpoint), render_size=node_support.RENDER_SIZE,
                     inference_threads=1, image_qos_reliability="reliable", inference_queue_length=1, diagnostics_period_s=0.2)
    path = params_file(folder / "params.yaml", **overrides)
    params = NodeParams.from_yaml(path)
    listener = Listener(params)
    node = start_node(ros_env, path, "--autostart")
    cameras = subprocess.Popen([sys.executable, str(HERE / "ros2_sim_cameras.py"), str(path), str(FRAME_SETS), str(RATE_HZ)],
                               env=ros_env, stdout=subprocess.PIPE, text=True)
    try:
        published = [json.loads(line) for line in cameras.stdout]
        assert cameras.wait(120) == 0
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            diagnostics = listener.last_diagnostics()
            if diagnostics and int(diagnostics["frame_sets_in"]) == FRAME_SETS and int(diagnostics["queue_length"]) == 0 \
                    and int(diagnostics["results_out"]) + int(diagnostics["dropped"]) == FRAME_SETS:
                break
            time.sleep(0.2)
        time.sleep(0.5)
    finally:
        try:
            node_output = stop_node(node, 60)
        finally:
            listener.close()
    return published, listener.inbox, listener.last_diagnostics(), node_output


def test_every_frame_set_gives_one_result_or_one_counted_drop(run):
    published, inbox, diagnostics, node_output = run
    assert len(published) == FRAME_SETS
    assert int(diagnostics["frame_sets_in"]) == FRAME_SETS, node_output
    assert len(inbox["cloud"]) + int(diagnostics["dropped"]) == FRAME_SETS
    assert len(inbox["labels"]) == len(inbox["markers"]) == len(inbox["cloud"]) == int(diagnostics["results_out"])


def test_stamps_and_frame_ids_propagate(run):
    published, inbox, _, _ = run
    frame_set_stamps = {sum(stamps.values()) // len(stamps) for stamps in published}
    for cloud, labels in zip(inbox["cloud"], inbox["labels"], strict=True):
        assert messages.stamp_ns(cloud.header) in frame_set_stamps
        assert messages.stamp_ns(labels.header) == messages.stamp_ns(cloud.header)
        assert (cloud.header.frame_id, labels.header.frame_id) == ("world", "cam0")


def test_point_clouds_arrive_well_formed(run):
    _, inbox, _, _ = run
    for cloud in inbox["cloud"]:
        decoded = messages.decode_point_cloud(cloud)
        assert cloud.point_step == 24 and cloud.row_step == 24 * cloud.width == len(np.asarray(cloud.data))
        assert len(decoded.points) == cloud.width and np.isfinite(decoded.points).all() == cloud.is_dense


def test_a_bad_params_file_is_refused_naming_the_parameter(ros_env, tmp_path):
    for body, named in (({"inference_queue_lenght": 3}, "inference_queue_lenght"), ({"sync_slop_s": 7.0}, "sync_slop_s")):
        node = start_node(ros_env, params_file(tmp_path / "bad.yaml", **body), "--autostart")
        output = node.communicate(timeout=120)[0]
        assert node.returncode == 2 and named in output, output


def test_configure_fails_cleanly_without_a_checkpoint(ros_env, tmp_path):
    path = params_file(tmp_path / "missing.yaml", rig_file=str(node_support.RIG_FILE), checkpoint=str(tmp_path / "absent.pt"))
    node = start_node(ros_env, path, "--autostart")
    output = node.communicate(timeout=120)[0]
    assert node.returncode == 2 and "checkpoint" in output and "absent.pt" in output, output
