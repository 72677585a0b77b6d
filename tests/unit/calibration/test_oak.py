"""The OAK source: what depthai allows without a device, and the frame-set logic.

No OAK camera is attached here. `StandInCamera` mocks one (hardware that cannot be here) to test
that a camera lost mid-stream is reported while the others keep serving; depthai itself is
exercised for what it can do without hardware (device listing, calibration handlers, host-side
pipeline nodes). Tests marked `hardware` need real OAK devices and are skipped here.
"""

from __future__ import annotations

import os
import queue
import threading
import time

import numpy as np
import pytest

dai = pytest.importorskip("depthai")

from slotlifter_calibration.oak import (  # noqa: E402
    CapturedFrame, DeviceLostError, MultiCameraSource, OakCameraConfig, OakDeviceError,
    OakSourceConfig, add_frame_sync, factory_camera, intrinsics_mismatch, open_oak_cameras,
)
from slotlifter_calibration.trigger import TriggerClock, TriggerPulse  # noqa: E402
from slotlifter_node.geometry.camera import Camera, look_at  # noqa: E402
from slotlifter_node.geometry.rig import Rig  # noqa: E402


def make_rig(names=("left", "right", "top")) -> Rig:
    K = np.array([[500.0, 0, 320.5], [0, 500.0, 240.5], [0, 0, 1]])
    cameras = tuple(Camera(name, 640, 480, K, look_at(np.array([0.5, 0.1 * i, 0.5]), np.zeros(3))) for i, name in enumerate(names))
    return Rig("test-rig", "world", cameras, np.eye(4), -np.ones(3), np.ones(3))


class StandInCamera:
    """Mocks an OAK device: a frame every period_s on the host clock; after `lose_after` frames
    it raises DeviceLostError as depthai does when the cable is pulled."""

    def __init__(self, period_s: float = 0.02, lose_after: int | None = None) -> None:
        self.period_s, self.lose_after = period_s, lose_after
        self.count = 0
        self.closed = threading.Event()

    def grab(self, timeout_s: float) -> CapturedFrame | None:
        if self.lose_after is not None and self.count >= self.lose_after:
            raise DeviceLostError("XLink: device disconnected")
        # all stand-ins expose at the ticks of one shared clock, with up to 2 ms of jitter
        period_ns = int(self.period_s * 1e9)
        tick = time.monotonic_ns() // period_ns + 1
        time.sleep(max(0.0, (tick * period_ns - time.monotonic_ns()) / 1e9))
        self.count += 1
        stamp = tick * period_ns + int(np.random.default_rng(tick).integers(0, 2_000_000))
        return CapturedFrame(np.zeros((480, 640, 3), np.uint8), stamp)

    def close(self) -> None:
        self.closed.set()


def test_no_device_gives_a_message_listing_what_is_connected():
    rig = make_rig()
    config = OakSourceConfig(cameras=(OakCameraConfig("left", "18443010D1E4F50F00"),))
    with pytest.raises(OakDeviceError) as error:
        open_oak_cameras(rig, config, on_status=lambda status: None)
    message = str(error.value)
    assert "18443010D1E4F50F00" in message and "'left'" in message
    connected = dai.Device.getAllAvailableDevices()
    for info in connected:
        assert info.getDeviceId() in message
    if not connected:
        assert "connected OAK devices: none" in message


def test_unknown_rig_camera_is_refused_before_touching_devices():
    with pytest.raises(OakDeviceError, match="not in rig"):
        open_oak_cameras(make_rig(), OakSourceConfig(cameras=(OakCameraConfig("back", "X"),)), lambda status: None)


def test_factory_calibration_scaled_to_the_rig_size_and_checked():
    calibration = dai.CalibrationHandler()
    socket = dai.CameraBoardSocket.CAM_A
    calibration.setCameraIntrinsics(socket, [[1000.0, 0, 959.5], [0, 1000.0, 539.5], [0, 0, 1]], 1920, 1080)
    calibration.setDistortionCoefficients(socket, [0.1, -0.05, 0.001, 0.002, 0.01] + [0.0] * 9)
    rig_camera = Camera("left", 640, 360, [[332, 0, 320], [0, 332, 180], [0, 0, 1]], np.eye(4))
    factory = factory_camera(calibration, rig_camera)
    # depthai scales its OpenCV-convention K by 1/3; the project convention adds half a pixel
    assert np.allclose(factory.K, [[1000 / 3, 0, 959.5 / 3 + 0.5], [0, 1000 / 3, 539.5 / 3 + 0.5], [0, 0, 1]], atol=1e-3)
    assert np.allclose(factory.dist[:5], [0.1, -0.05, 0.001, 0.002, 0.01], atol=1e-6)
    assert factory.cam_to_world is rig_camera.cam_to_world or np.array_equal(factory.cam_to_world, rig_camera.cam_to_world)
    assert intrinsics_mismatch(rig_camera, factory, tolerance=0.01) == ""
    off = Camera("left", 640, 360, [[300, 0, 320], [0, 300, 180], [0, 0, 1]], np.eye(4))
    assert "fx" in intrinsics_mismatch(off, factory, tolerance=0.01)


def test_host_side_pipeline_nodes_build_without_a_device():
    pipeline = dai.Pipeline(False)  # host-only: depthai refuses device nodes without hardware
    sync = add_frame_sync(pipeline, fps=20.0)
    assert sync.runOnHost()
    assert abs(sync.getSyncThreshold().total_seconds() - 0.025) < 1e-9
    assert sync.inputs["colour"] is not None and sync.inputs["depth"] is not None
    with pytest.raises(RuntimeError, match="host only"):
        pipeline.create(dai.node.Camera)  # why OakDevice's pipeline is only tested on hardware


def _run_source(grabbers, duration_s=0.6, **kwargs):
    sets, statuses = queue.Queue(), queue.Queue()
    source = MultiCameraSource(make_rig(tuple(grabbers)), grabbers, sets.put, statuses.put, **kwargs).start()
    time.sleep(duration_s)
    source.stop()
    return list(sets.queue), list(statuses.queue), source


def test_a_lost_camera_is_reported_and_the_others_keep_serving():
    grabbers = {"left": StandInCamera(), "right": StandInCamera(lose_after=5), "top": StandInCamera()}
    frame_sets, statuses, source = _run_source(grabbers, slop_ns=8_000_000)
    lost = [status for status in statuses if status.state == "lost"]
    assert [status.camera for status in lost] == ["right"] and "XLink" in lost[0].message
    assert source.live_cameras == ("left", "top")
    after_loss = [fs for fs in frame_sets if "right" not in fs.frames]
    assert len(after_loss) >= 10  # ~25 frame sets after the loss at 50 Hz
    complete_after = [fs for fs in after_loss[2:] if set(fs.frames) == {"left", "top"}]
    assert len(complete_after) >= 0.6 * len(after_loss[2:])  # a loaded CI machine makes threads miss ticks
    assert all(fs.missing_cameras == ("right",) for fs in complete_after)
    assert [fs.sequence for fs in frame_sets] == list(range(1, len(frame_sets) + 1))
    assert all(grabber.closed.is_set() for grabber in grabbers.values())


def test_frames_of_one_trigger_pulse_share_its_stamp():
    clock = TriggerClock(match_tolerance_ns=8_000_000)
    first_tick = time.monotonic_ns() // 20_000_000
    for counter in range(200):  # a 50 Hz trigger board whose clock runs with the stand-ins' clock
        board_us = (first_tick + counter) * 20_000
        clock.add_pulse(TriggerPulse(counter, board_us, board_us * 1000 + 300_000))
    grabbers = {"left": StandInCamera(), "right": StandInCamera()}
    frame_sets, _, _ = _run_source(grabbers, duration_s=0.5, trigger_clock=clock, slop_ns=1_000_000)
    assert len(frame_sets) >= 10
    for frame_set in frame_sets:
        stamps = {frame.stamp_ns for frame in frame_set.frames.values()}
        assert stamps == {frame_set.stamp_ns}
        # the pulse's stamp: its board time plus the smallest serial latency seen (0.3 ms)
        assert (frame_set.stamp_ns - 300_000) % 20_000_000 == 0


@pytest.mark.hardware
@pytest.mark.skipif(not os.environ.get("SLOTLIFTER_OAK_DEVICE"), reason="needs an OAK camera: set SLOTLIFTER_OAK_DEVICE to its device id")
def test_real_oak_streams_colour_and_depth():
    rig = make_rig(("oak",))
    config = OakSourceConfig(cameras=(OakCameraConfig("oak", os.environ["SLOTLIFTER_OAK_DEVICE"], depth=True),))
    statuses = []
    rig, devices = open_oak_cameras(rig, config, statuses.append)
    frame_sets, _, _ = _run_source(devices, duration_s=3.0)
    assert frame_sets and frame_sets[-1].frames["oak"].image.shape == (480, 640, 3)
    assert frame_sets[-1].frames["oak"].depth.shape == (480, 640)


def test_the_robot_launch_file_describes_cameras_and_trigger():
    import pathlib

    import yaml

    from slotlifter_calibration.oak import source_config_from_mapping

    launch = pathlib.Path(__file__).resolve().parents[3] / "launch" / "robot_oak.yaml"
    config, trigger = source_config_from_mapping(yaml.safe_load(launch.read_text())["oak"], f"{launch}: oak")
    assert [camera.camera for camera in config.cameras] == ["left", "right", "top"]
    assert all(isinstance(camera.device_id, str) for camera in config.cameras)
    assert trigger is not None and trigger.port.startswith("/dev/serial/by-id/")
    with pytest.raises(ValueError, match="cameras\\[0\\]: needs 'camera' and 'device_id'"):
        source_config_from_mapping({"cameras": [{"camera": "left"}]}, "oak")
    with pytest.raises(ValueError, match="'trigger' needs 'port'"):
        source_config_from_mapping({"cameras": [{"camera": "left", "device_id": "X"}], "trigger": {"baud": 9600}}, "oak")
