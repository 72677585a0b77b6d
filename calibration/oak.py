"""Live OAK cameras (Luxonis, through depthai v3) as a source of synchronised `FrameSet`s.

Each rig camera is one OAK device, named by its depthai device id (`OakCameraConfig`); the rig
file gives its calibrated size, intrinsics and pose. Per device a pipeline streams the colour
camera (CAM_A) at the rig's image size, optionally with stereo depth aligned to it (a depthai
Sync node pairs the two). The device's factory calibration is read at start-up and either
checked against the rig file (a mismatch is reported as a status) or used instead of it.

`MultiCameraSource` runs one thread per camera and groups frames into frame sets: with a
`TriggerClock` every frame is stamped with its trigger pulse; without one, frames within
`slop_ns` of each other form a set. A camera that fails mid-stream is reported through
`on_status` and dropped from the set it waits for, so the other cameras keep serving; the
frame sets then list it as missing (`FrameSet.missing_cameras`).

depthai time stamps are host-synchronised monotonic times; they are moved onto the epoch clock
(`time.time_ns`) that frame sets, bags and the trigger reader use.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, replace
from typing import Callable, Protocol

import numpy as np

from slotlifter_node.geometry.conventions import OPENCV_TO_PROJECT_PIXELS
from slotlifter_calibration.trigger import TriggerClock
from slotlifter_node.frames import CameraFrame, FrameSet
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import Rig

STEREO_SIZE = (640, 400)  # the OAK mono sensors' 400p mode, enough for tabletop depth


class OakDeviceError(RuntimeError):
    """A device that cannot be opened or streamed; names the camera, the device and what is connected."""


class DeviceLostError(RuntimeError):
    """A camera stopped delivering (unplugged, crashed, XLink error)."""


@dataclass(frozen=True)
class OakCameraConfig:
    """One rig camera served by one OAK device.

    camera: the camera's name in the rig file; device_id: depthai device id (the MXID printed by
    `slotlifter`'s error message or depthai's device list); depth: also stream aligned stereo
    depth; external_trigger: expose on the sync input (FSIN) pulses of a trigger board.
    """

    camera: str
    device_id: str
    depth: bool = False
    external_trigger: bool = False


@dataclass(frozen=True)
class OakSourceConfig:
    cameras: tuple[OakCameraConfig, ...]
    fps: float = 15.0  # free-running rate; with external_trigger the trigger board sets the rate
    slop_ns: int = 20_000_000  # frames this close form one set (no trigger clock)
    use_factory_intrinsics: bool = False  # True: K and dist from the device, pose from the rig
    intrinsics_tolerance: float = 0.01  # relative focal/centre difference reported as a mismatch


@dataclass(frozen=True)
class CameraStatus:
    """A change in one camera's state. state: 'streaming', 'mismatch' (factory intrinsics
    disagree with the rig file; still streaming) or 'lost'."""

    camera: str
    state: str
    message: str


@dataclass(frozen=True, eq=False)
class CapturedFrame:
    """image: (H, W, 3) uint8 RGB; depth: (H, W) float32 metres, NaN = none; stamp_ns: epoch ns."""

    image: np.ndarray
    stamp_ns: int
    depth: np.ndarray | None = None


class FrameGrabber(Protocol):
    """One opened camera. grab: the next frame, or None if none came within timeout_s; raises
    DeviceLostError when the camera is gone."""

    def grab(self, timeout_s: float) -> CapturedFrame | None: ...

    def close(self) -> None: ...


# --- depthai -----------------------------------------------------------------------------------


def connected_devices() -> list[str]:
    """'<device id> (<name>, <state>)' for every OAK depthai can see."""
    import depthai as dai

    return [f"{info.getDeviceId()} ({info.name}, {info.state.name})" for info in dai.Device.getAllAvailableDevices()]


def _missing_device_message(config: OakCameraConfig, connected: list[str]) -> str:
    listing = "; ".join(connected) if connected else "none (check the USB cable and udev rules)"
    return f"camera {config.camera!r}: OAK device {config.device_id} is not connected; connected OAK devices: {listing}"


def factory_camera(calibration, rig_camera: Camera) -> Camera:
    """The device's factory intrinsics for CAM_A at the rig camera's image size, with its pose.

    calibration: a depthai CalibrationHandler (`device.readCalibration()`).
    """
    import depthai as dai

    socket = dai.CameraBoardSocket.CAM_A
    K = np.asarray(calibration.getCameraIntrinsics(socket, rig_camera.width, rig_camera.height), dtype=np.float64)
    K[:2, 2] += OPENCV_TO_PROJECT_PIXELS  # depthai reports OpenCV's convention
    dist = np.asarray(calibration.getDistortionCoefficients(socket), dtype=np.float64)
    return replace(rig_camera, K=K, dist=dist)


def intrinsics_mismatch(rig_camera: Camera, factory: Camera, tolerance: float) -> str:
    """'' when the rig file's K agrees with the factory's within `tolerance` (relative), else why not."""
    rig_values, factory_values = rig_camera.K[[0, 1, 0, 1], [0, 1, 2, 2]], factory.K[[0, 1, 0, 1], [0, 1, 2, 2]]
    relative = np.abs(rig_values - factory_values) / factory_values
    if np.all(relative <= tolerance):
        return ""
    names = ("fx", "fy", "cx", "cy")
    worst = int(np.argmax(relative))
    return (f"camera {rig_camera.name!r}: rig file {names[worst]} = {rig_values[worst]:.1f} px, device factory "
            f"calibration {factory_values[worst]:.1f} px ({relative[worst] * 100:.1f} % apart); recalibrate or check the device id")


def add_frame_sync(pipeline, fps: float):
    """A Sync node pairing colour and depth messages of one capture (run on the host)."""
    import datetime

    import depthai as dai

    sync = pipeline.create(dai.node.Sync)
    sync.setRunOnHost(True)
    sync.setSyncThreshold(datetime.timedelta(seconds=0.5 / fps))
    return sync


class OakDevice:
    """A FrameGrabber for one OAK device: opens it, builds and starts its pipeline."""

    def __init__(self, config: OakCameraConfig, rig_camera: Camera, fps: float) -> None:
        import depthai as dai

        connected = {info.getDeviceId() for info in dai.Device.getAllAvailableDevices()}
        if config.device_id not in connected:
            raise OakDeviceError(_missing_device_message(config, connected_devices()))
        try:
            self.device = dai.Device(dai.DeviceInfo(config.device_id))
        except RuntimeError as error:
            raise OakDeviceError(f"camera {config.camera!r}: cannot open OAK device {config.device_id}: {error}") from error
        self.config = config
        self.calibration = self.device.readCalibration()
        self.pipeline = dai.Pipeline(self.device)
        self._queue = self._build(dai, rig_camera, fps)
        self.pipeline.start()
        # depthai stamps are on the host's monotonic clock; frame sets use the epoch
        self._epoch_offset_ns = time.time_ns() - time.monotonic_ns()

    def _build(self, dai, rig_camera: Camera, fps: float):
        colour_camera = self.pipeline.create(dai.node.Camera).build(dai.CameraBoardSocket.CAM_A)
        if self.config.external_trigger:
            colour_camera.initialControl.setFrameSyncMode(dai.CameraControl.FrameSyncMode.INPUT)
        colour = colour_camera.requestOutput((rig_camera.width, rig_camera.height), dai.ImgFrame.Type.RGB888i, fps=fps)
        if not self.config.depth:
            return colour.createOutputQueue(maxSize=4, blocking=False)
        stereo = self.pipeline.create(dai.node.StereoDepth)
        for socket, stereo_input in ((dai.CameraBoardSocket.CAM_B, stereo.left), (dai.CameraBoardSocket.CAM_C, stereo.right)):
            self.pipeline.create(dai.node.Camera).build(socket).requestOutput(STEREO_SIZE, fps=fps).link(stereo_input)
        stereo.setDepthAlign(dai.CameraBoardSocket.CAM_A)
        stereo.setOutputSize(rig_camera.width, rig_camera.height)
        sync = add_frame_sync(self.pipeline, fps)
        colour.link(sync.inputs["colour"])
        stereo.depth.link(sync.inputs["depth"])
        return sync.out.createOutputQueue(maxSize=4, blocking=False)

    def grab(self, timeout_s: float) -> CapturedFrame | None:
        import datetime

        if self.device.isClosed() or not self.pipeline.isRunning():
            raise DeviceLostError(f"OAK device {self.config.device_id} closed")
        try:
            message = self._queue.get(datetime.timedelta(seconds=timeout_s))
        except RuntimeError as error:  # XLink errors surface as RuntimeError
            raise DeviceLostError(f"OAK device {self.config.device_id}: {error}") from error
        if message is None:
            return None
        colour = message["colour"] if self.config.depth else message
        depth = None
        if self.config.depth:
            millimetres = message["depth"].getFrame().astype(np.float32)
            depth = np.where(millimetres > 0, millimetres / 1000.0, np.nan).astype(np.float32)
        stamp_ns = int(colour.getTimestamp().total_seconds() * 1e9) + self._epoch_offset_ns
        return CapturedFrame(colour.getCvFrame()[..., ::-1].copy(), stamp_ns, depth)

    def close(self) -> None:
        self.pipeline.stop()
        self.device.close()


def open_oak_cameras(rig: Rig, config: OakSourceConfig,
                     on_status: Callable[[CameraStatus], None]) -> tuple[Rig, dict[str, OakDevice]]:
    """Open every configured device; returns the rig (factory intrinsics if configured) and the grabbers.

    Fails with OakDeviceError, listing what is connected, if any device is missing: a rig that
    starts without a camera would silently serve a different geometry than it was trained for.
    """
    unknown = [camera.camera for camera in config.cameras if camera.camera not in rig.camera_names]
    if unknown:
        raise OakDeviceError(f"cameras {unknown} are not in rig {rig.name!r}; it has {list(rig.camera_names)}")
    devices: dict[str, OakDevice] = {}
    cameras = {camera.name: camera for camera in rig.cameras}
    try:
        for camera_config in config.cameras:
            device = OakDevice(camera_config, cameras[camera_config.camera], config.fps)
            devices[camera_config.camera] = device
            factory = factory_camera(device.calibration, cameras[camera_config.camera])
            mismatch = intrinsics_mismatch(cameras[camera_config.camera], factory, config.intrinsics_tolerance)
            if mismatch:
                on_status(CameraStatus(camera_config.camera, "mismatch", mismatch))
            if config.use_factory_intrinsics:
                cameras[camera_config.camera] = factory
    except Exception:
        for device in devices.values():
            device.close()
        raise
    return rig.with_cameras(tuple(cameras[camera.name] for camera in rig.cameras)), devices


# --- frame sets from any grabbers ------------------------------------------------------------------


class MultiCameraSource:
    """Threads that grab from every camera and hand complete (or partial) frame sets to on_frame_set.

    rig: calibration of every camera (FrameSet.expected_cameras is all of them).
    grabbers: camera name -> opened camera.
    trigger_clock: stamp frames by trigger pulse; frames with no pulse near them are dropped.
    """

    def __init__(self, rig: Rig, grabbers: dict[str, FrameGrabber], on_frame_set: Callable[[FrameSet], None],
                 on_status: Callable[[CameraStatus], None] = lambda status: None, slop_ns: int = 20_000_000,
                 trigger_clock: TriggerClock | None = None, grab_timeout_s: float = 0.5) -> None:
        self.rig, self.grabbers = rig, grabbers
        self._on_frame_set, self._on_status = on_frame_set, on_status
        self._slop_ns, self._trigger_clock, self._grab_timeout_s = slop_ns, trigger_clock, grab_timeout_s
        self._live = set(grabbers)
        self._pending: dict[str, CameraFrame] = {}
        self._pending_stamp = 0
        self._sequence = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._serve, args=(name,), name=f"camera-{name}", daemon=True) for name in grabbers]

    def start(self) -> "MultiCameraSource":
        for thread in self._threads:
            thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(2 * self._grab_timeout_s + 1)
        for grabber in self.grabbers.values():
            grabber.close()

    @property
    def live_cameras(self) -> tuple[str, ...]:
        with self._lock:
            return tuple(sorted(self._live))

    def _serve(self, name: str) -> None:
        self._on_status(CameraStatus(name, "streaming", f"camera {name!r} streaming"))
        while not self._stop.is_set():
            try:
                captured = self.grabbers[name].grab(self._grab_timeout_s)
            except (DeviceLostError, RuntimeError) as error:
                self._lose(name, error)
                return
            if captured is not None:
                self._add(name, captured)

    def _lose(self, name: str, error: Exception) -> None:
        with self._lock:
            self._live.discard(name)
            self._pending.pop(name, None)
            complete = self._take_if_complete()
        self._on_status(CameraStatus(name, "lost", f"camera {name!r} lost: {error}; the other cameras keep serving"))
        if complete is not None:
            self._on_frame_set(complete)

    def _add(self, name: str, captured: CapturedFrame) -> None:
        stamp_ns = captured.stamp_ns
        if self._trigger_clock is not None:
            pulse = self._trigger_clock.stamp_for(stamp_ns)
            if pulse is None:
                return  # a frame no trigger pulse explains (a free-running start-up frame)
            stamp_ns = pulse.stamp_ns
        frame = CameraFrame(captured.image, self.rig.camera(name), stamp_ns, captured.depth)
        ready = []
        with self._lock:
            if self._pending and (name in self._pending or abs(stamp_ns - self._pending_stamp) > self._slop_ns):
                ready.append(self._take())  # the set this frame cannot join is as complete as it gets
            if not self._pending:
                self._pending_stamp = stamp_ns
            self._pending[name] = frame
            complete = self._take_if_complete()
        for frame_set in ready + ([complete] if complete is not None else []):
            self._on_frame_set(frame_set)

    def _take_if_complete(self) -> FrameSet | None:
        return self._take() if self._pending and self._live <= set(self._pending) else None

    def _take(self) -> FrameSet:
        frames, self._pending = self._pending, {}
        stamps = [frame.stamp_ns for frame in frames.values()]
        stamp = stamps[0] if self._trigger_clock is not None else int(np.mean(stamps))
        self._sequence += 1
        return FrameSet(frames, self.rig.camera_names, stamp, self._sequence, self.rig.frame_id)


# --- a real rig from a launch file -----------------------------------------------------------------


@dataclass(frozen=True)
class TriggerSettings:
    port: str  # serial device of the trigger board; prefer a stable /dev/serial/by-id/... name
    baudrate: int = 115200


def source_config_from_mapping(values: dict, where: str) -> tuple[OakSourceConfig, TriggerSettings | None]:
    """The `oak:` section of a launch file (launch/robot_oak.yaml) -> configs; errors name the field."""
    known = {spec for spec in OakSourceConfig.__dataclass_fields__} | {"trigger"}
    if not isinstance(values, dict) or set(values) - known:
        raise ValueError(f"{where}: expected a mapping with fields {sorted(known)}, got {values!r}")
    cameras = values.get("cameras")
    if not isinstance(cameras, list) or not cameras:
        raise ValueError(f"{where}: field 'cameras' must list at least one {{camera, device_id}}")
    camera_fields = set(OakCameraConfig.__dataclass_fields__)
    for index, camera in enumerate(cameras):
        if not isinstance(camera, dict) or not {"camera", "device_id"} <= set(camera) <= camera_fields:
            raise ValueError(f"{where}: cameras[{index}]: needs 'camera' and 'device_id', may have {sorted(camera_fields)}; got {camera!r}")
    trigger = values.get("trigger")
    if trigger is not None and (not isinstance(trigger, dict) or "port" not in trigger or set(trigger) - {"port", "baudrate"}):
        raise ValueError(f"{where}: field 'trigger' needs 'port' (and optionally 'baudrate'), got {trigger!r}")
    config = OakSourceConfig(
        cameras=tuple(OakCameraConfig(**{key: (str(value) if key == "device_id" else value) for key, value in camera.items()}) for camera in cameras),
        **{key: value for key, value in values.items() if key not in ("cameras", "trigger")})
    return config, TriggerSettings(**trigger) if trigger else None


def serve_oak_rig(rig: Rig, config: OakSourceConfig, trigger: TriggerSettings | None,
                  on_frame_set: Callable[[FrameSet], None], on_status: Callable[[object], None],
                  stop: threading.Event) -> None:
    """Open the cameras (and the trigger board), serve frame sets until `stop` is set."""
    from slotlifter_calibration.trigger import TriggerReader

    rig, devices = open_oak_cameras(rig, config, on_status)
    clock = TriggerClock() if trigger else None
    reader = TriggerReader(trigger.port, clock.add_pulse, on_status, trigger.baudrate).start() if trigger else None
    source = MultiCameraSource(rig, devices, on_frame_set, on_status, config.slop_ns, clock).start()
    try:
        stop.wait()
    finally:
        source.stop()
        if reader is not None:
            reader.stop()
