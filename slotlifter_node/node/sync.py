"""Approximate-time synchronisation of N camera streams into FrameSets.

The idea is message_filters' ApproximateTimeSynchronizer (its Python variant): keep the last
`queue_size` images per camera; when an image arrives, look for one image per other camera
whose stamps all lie within `slop` of each other, nearest stamps first; on a match emit the
frame set and forget everything at or before the matched stamps. message_filters cannot be
installed here, and it waits for a dead camera for ever; this one stops waiting for a camera
whose newest stamp is `camera_timeout` older than the newest stamp of any camera, and emits
frame sets without it (reported in FrameSet.missing_cameras) while `min_cameras` are left.

Only stamps count, never arrival times, so the bag-replay helper gets the same frame sets as
the live node. Not thread-safe: the node core calls it under its lock.
"""

from __future__ import annotations

import collections
import itertools
import threading
from dataclasses import dataclass
from typing import Any

from slotlifter_node.frames import CameraFrame, FrameSet


@dataclass(frozen=True)
class SyncConfig:
    """cameras: names expected (rig file order); slop_ns, camera_timeout_ns: nanoseconds."""

    cameras: tuple[str, ...]
    slop_ns: int
    queue_size: int
    camera_timeout_ns: int
    min_cameras: int
    frame_id: str

    def __post_init__(self) -> None:
        if not self.cameras:
            raise ValueError("SyncConfig.cameras is empty")
        if self.min_cameras > len(self.cameras):
            raise ValueError(f"SyncConfig.min_cameras={self.min_cameras} but only {len(self.cameras)} cameras")


class ApproximateTimeSync:
    def __init__(self, config: SyncConfig) -> None:
        self.config = config
        self._queues: dict[str, dict[int, CameraFrame]] = {name: {} for name in config.cameras}
        self._last_stamp: dict[str, int] = {}
        self._newest_stamp: int | None = None
        self._next_sequence = 0
        self.unmatched_images = 0  # images that never became part of a frame set

    def add(self, frame: CameraFrame) -> FrameSet | None:
        """Queue one camera's image; return the frame set it completes, if any."""
        name = frame.camera.name
        if name not in self._queues:
            raise ValueError(f"image from camera {name!r}, which is not one of {list(self.config.cameras)}")
        self._note_stamp(name, frame.stamp_ns)
        queue = self._queues[name]
        queue[frame.stamp_ns] = frame
        while len(queue) > self.config.queue_size:
            del queue[min(queue)]
            self.unmatched_images += 1
        return self._match(name, frame.stamp_ns)

    def alive_cameras(self) -> tuple[str, ...]:
        """Cameras whose newest stamp is within camera_timeout of the newest stamp seen."""
        if self._newest_stamp is None:
            return self.config.cameras
        horizon = self._newest_stamp - self.config.camera_timeout_ns
        return tuple(name for name in self.config.cameras if self._last_stamp[name] >= horizon)

    def _note_stamp(self, name: str, stamp: int) -> None:
        if self._newest_stamp is None:
            # A camera not heard from yet counts as alive from the first image of any camera on.
            self._last_stamp = dict.fromkeys(self.config.cameras, stamp)
        self._last_stamp[name] = max(self._last_stamp[name], stamp)
        self._newest_stamp = max(self._newest_stamp or stamp, stamp)

    def _match(self, name: str, stamp: int) -> FrameSet | None:
        others = [camera for camera in self.alive_cameras() if camera != name]
        if len(others) + 1 < self.config.min_cameras:
            return None
        candidates = []
        for camera in others:
            near = sorted((s for s in self._queues[camera] if abs(s - stamp) <= self.config.slop_ns), key=lambda s: abs(s - stamp))
            if not near:
                return None
            candidates.append(near)
        for combination in itertools.product(*candidates):
            stamps = (stamp, *combination)
            if max(stamps) - min(stamps) <= self.config.slop_ns:
                return self._emit(dict(zip((name, *others), stamps)))
        return None

    def _emit(self, chosen: dict[str, int]) -> FrameSet:
        frames = {camera: self._queues[camera][stamp] for camera, stamp in chosen.items()}
        for camera, stamp in chosen.items():
            queue = self._queues[camera]
            passed_over = [s for s in queue if s <= stamp]
            self.unmatched_images += len(passed_over) - 1
            for old in passed_over:
                del queue[old]
        sequence, self._next_sequence = self._next_sequence, self._next_sequence + 1
        ordered = {camera: frames[camera] for camera in self.config.cameras if camera in frames}
        mean_stamp = sum(chosen.values()) // len(chosen)
        return FrameSet(ordered, self.config.cameras, mean_stamp, sequence, self.config.frame_id)


class DepthBuffer:
    """One camera's latest depth images (decoded, or still messages), waiting for the colour
    image of their stamp. Thread-safe: depth and colour callbacks may run on different threads."""

    def __init__(self, size: int, slop_ns: int) -> None:
        self._waiting: collections.deque[tuple[int, Any]] = collections.deque(maxlen=size)
        self._slop_ns = slop_ns
        self._lock = threading.Lock()

    def add(self, depth: Any, stamp_ns: int) -> None:
        with self._lock:
            self._waiting.append((stamp_ns, depth))

    def take(self, stamp_ns: int) -> Any | None:
        """The depth image closest to stamp_ns within the slop (older ones are dropped), or None."""
        with self._lock:
            if not self._waiting:
                return None
            offset, closest = min((abs(stamp - stamp_ns), index) for index, (stamp, _) in enumerate(self._waiting))
            if offset > self._slop_ns:
                return None
            depth = self._waiting[closest][1]
            for _ in range(closest + 1):
                self._waiting.popleft()
            return depth
