"""The node without any middleware: images in, synchronised frame sets, inference, results out.

Transports call `on_image` / `on_camera_info` from their own threads and hand `on_result`
to the core; nothing here imports ROS or Zenoh. Back-pressure follows what a grasp planner
wants: the freshest scene. Frame sets wait in a queue of `inference_queue_length`; when it is
full the OLDEST frame set is dropped and counted, and the subscriber never blocks. Inference
runs in one worker thread; every result carries its input frame set's stamp, sequence and
frame id, so that (results + drops + failures) always equals the frame sets synchronised.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import threading
import time
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from slotlifter_node.frames import CameraFrame, FrameSet, SceneObjects
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.node.params import NodeParams
from slotlifter_node.node.sync import ApproximateTimeSync, SyncConfig

log = logging.getLogger(__name__)


class Pipeline(Protocol):
    """What the node runs per frame set: `slotlifter_node.perception.Perception` in production."""

    def process(self, frame_set: FrameSet) -> SceneObjects: ...


class DropOldestQueue:
    """A bounded FIFO whose `put` never blocks: a full queue gives up its oldest item."""

    def __init__(self, capacity: int) -> None:
        self._items: collections.deque = collections.deque()
        self._capacity = capacity
        self._ready = threading.Condition()
        self._closed = False

    def put(self, item) -> object | None:
        """Append; return the item dropped to make room, if any."""
        with self._ready:
            dropped = self._items.popleft() if len(self._items) >= self._capacity else None
            self._items.append(item)
            self._ready.notify()
            return dropped

    def get(self) -> object | None:
        """The oldest item, waiting for one; None once closed."""
        with self._ready:
            self._ready.wait_for(lambda: self._items or self._closed)
            return self._items.popleft() if self._items else None

    def close(self) -> list:
        """Wake the consumer for good; return what was still waiting."""
        with self._ready:
            self._closed = True
            left, self._items = list(self._items), collections.deque()
            self._ready.notify_all()
            return left

    def __len__(self) -> int:
        with self._ready:
            return len(self._items)


@dataclass(frozen=True)
class NodeDiagnostics:
    """Counters since start, and rates/latencies over the last `rate_window_s` seconds.

    latency: seconds from a frame set's completion (its last image arriving) to its result.
    """

    frame_sets_in: int
    results_out: int
    dropped: int
    failed: int
    queue_length: int
    unmatched_images: int
    input_rate_hz: float
    output_rate_hz: float
    latency_mean_s: float
    latency_max_s: float
    dropped_recently: int
    failed_recently: int
    missing_cameras: tuple[str, ...]
    last_error: str

    def as_key_values(self) -> list[tuple[str, str]]:
        return [(spec.name, _format_value(getattr(self, spec.name))) for spec in dataclasses.fields(self)]

    def summary(self) -> str:
        text = f"{self.output_rate_hz:.1f} Hz out, latency {self.latency_mean_s * 1e3:.0f} ms, {self.dropped} dropped"
        if self.missing_cameras:
            text += f", missing cameras {', '.join(self.missing_cameras)}"
        return text + (f", last error: {self.last_error}" if self.failed_recently else "")


def _format_value(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, tuple):
        return ",".join(value)
    return str(value)


@dataclass
class _Pending:
    frame_set: FrameSet
    completed_at: float  # monotonic seconds


class NodeCore:
    """Synchronise, queue and infer.

    cameras: the rig's cameras (names, poses, intrinsics), in rig order.
    on_result: called from the worker thread with every result, already stamped.
    clock: monotonic seconds; injectable for tests.
    """

    def __init__(self, params: NodeParams, cameras: tuple[Camera, ...], frame_id: str, pipeline: Pipeline,
                 on_result: Callable[[SceneObjects], None], clock: Callable[[], float] = time.monotonic) -> None:
        self.params = params
        self._cameras = {camera.name: camera for camera in cameras}
        self._pipeline = pipeline
        self._on_result = on_result
        self._clock = clock
        self._sync = ApproximateTimeSync(SyncConfig(
            cameras=tuple(self._cameras), slop_ns=int(params.sync_slop_s * 1e9), queue_size=params.sync_queue_size,
            camera_timeout_ns=int(params.camera_timeout_s * 1e9), min_cameras=min(params.min_cameras, len(cameras)),
            frame_id=frame_id,
        ))
        self._queue = DropOldestQueue(params.inference_queue_length)
        self._lock = threading.Lock()
        self._counts = collections.Counter()
        self._events: dict[str, collections.deque] = {k: collections.deque() for k in ("in", "out", "drop", "fail")}
        self._latencies: collections.deque = collections.deque()
        self._missing: tuple[str, ...] = ()
        self._last_error = ""
        self._worker: threading.Thread | None = None
        self._created_at = clock()

    # --- input side (transport threads) ---

    def on_camera_info(self, camera: Camera) -> None:
        """New intrinsics for a rig camera (its pose stays the rig file's)."""
        if camera.name not in self._cameras:
            raise ValueError(f"camera_info for camera {camera.name!r}, which is not one of {list(self._cameras)}")
        with self._lock:
            self._cameras[camera.name] = camera

    def on_image(self, camera_name: str, image: np.ndarray, stamp_ns: int, depth: np.ndarray | None = None) -> None:
        """One camera image (H, W, 3) uint8 RGB; never blocks on inference."""
        with self._lock:
            if camera_name not in self._cameras:
                raise ValueError(f"image for camera {camera_name!r}, which is not one of {list(self._cameras)}")
            frame_set = self._sync.add(CameraFrame(image, self._cameras[camera_name], int(stamp_ns), depth))
        if frame_set is not None:
            self.submit(frame_set)

    def submit(self, frame_set: FrameSet) -> None:
        """Queue a synchronised frame set for inference, dropping the oldest waiting one if full."""
        now = self._clock()
        dropped = self._queue.put(_Pending(frame_set, now))
        with self._lock:
            self._count("in", now)
            self._missing = frame_set.missing_cameras
            if dropped is not None:
                self._count("drop", now)
                log.debug("dropped frame set %d: inference is slower than the cameras", dropped.frame_set.sequence)

    # --- worker ---

    def start(self) -> None:
        if self._worker is not None:
            raise RuntimeError("NodeCore already started")
        self._worker = threading.Thread(target=self._work, name="slotlifter-inference", daemon=True)
        self._worker.start()

    def stop(self) -> None:
        """Stop after the frame set in progress; frame sets still waiting count as dropped."""
        left = self._queue.close()
        with self._lock:
            for _ in left:
                self._count("drop", self._clock())
        if self._worker is not None:
            self._worker.join()

    def wait_idle(self, timeout_s: float) -> bool:
        """Block until every submitted frame set has a result, a drop or a failure (tests, demo)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                c = self._counts
                if c["in"] == c["out"] + c["drop"] + c["fail"]:
                    return True
            time.sleep(0.01)
        return False

    def _work(self) -> None:
        while (pending := self._queue.get()) is not None:
            frame_set = pending.frame_set
            try:
                result = self._pipeline.process(frame_set)
            except Exception as error:  # noqa: BLE001 - a bad frame set must not stop the node
                log.warning("frame set %d failed: %s", frame_set.sequence, error)
                with self._lock:
                    self._count("fail", self._clock())
                    self._last_error = f"frame set {frame_set.sequence}: {error}"
                continue
            # The pipeline copies these; setting them here makes the contract the node's own.
            result = dataclasses.replace(result, stamp_ns=frame_set.stamp_ns, sequence=frame_set.sequence,
                                         frame_id=frame_set.frame_id, missing_cameras=frame_set.missing_cameras)
            self._on_result(result)
            now = self._clock()
            with self._lock:
                self._count("out", now)
                self._latencies.append((now, now - pending.completed_at))

    # --- diagnostics ---

    def _count(self, kind: str, now: float) -> None:
        self._counts[kind] += 1
        self._events[kind].append(now)

    def diagnostics(self) -> NodeDiagnostics:
        now = self._clock()
        window = self.params.rate_window_s
        span = min(window, max(now - self._created_at, 1e-3))  # a young node has not filled the window yet
        with self._lock:
            for events in self._events.values():
                while events and events[0] < now - window:
                    events.popleft()
            while self._latencies and self._latencies[0][0] < now - window:
                self._latencies.popleft()
            latencies = [latency for _, latency in self._latencies]
            c = self._counts
            return NodeDiagnostics(
                frame_sets_in=c["in"], results_out=c["out"], dropped=c["drop"], failed=c["fail"],
                queue_length=len(self._queue), unmatched_images=self._sync.unmatched_images,
                input_rate_hz=len(self._events["in"]) / span, output_rate_hz=len(self._events["out"]) / span,
                latency_mean_s=float(np.mean(latencies)) if latencies else 0.0,
                latency_max_s=float(np.max(latencies)) if latencies else 0.0,
                dropped_recently=len(self._events["drop"]), failed_recently=len(self._events["fail"]),
                missing_cameras=self._missing, last_error=self._last_error,
            )
