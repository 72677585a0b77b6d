"""Offline replay: recorded robot bags in, the node's results out, nothing lost.

The flow is the live node's, fed from a bag instead of subscriptions:

    bag (images, camera_info, depth, /tf_static)  --decode-->  CameraFrame per image
      --ApproximateTimeSync (node/sync.py, the node's parameters)-->  FrameSet
      --Perception.process-->  SceneObjects  --messages.py-->  result bag (transport/bag.py)

Every frame set of the input ends in exactly one record on `STATUS_TOPIC` (and in the summary):
processed, or dropped with a reason. Images that never became part of a frame set (a camera
missed the trigger, an image did not decode, its calibration is wrong) are grouped by stamp
into the frame sets they should have formed, so a drop is counted once per frame set, with the
cameras and the cause. The result bag is written in segments (see transport/bag.py): an
interrupted replay leaves a valid bag, and `resume=True` reads its status records and carries
on with the frame sets it does not hold yet.
"""

from __future__ import annotations

import enum
import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml

from slotlifter_node import messages, ros_codecs
from slotlifter_node.frames import CameraFrame, FrameSet, SceneObjects
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import Rig
from slotlifter_node.node.params import NodeParams
from slotlifter_node.node.sync import ApproximateTimeSync, DepthBuffer, SyncConfig
from slotlifter_node.stop_request import StopRequest
from slotlifter_node.transport.bag import BagError, BagMessage, BagReader, ResultBagWriter, SegmentPolicy, TopicSummary

log = logging.getLogger(__name__)

STATUS_TOPIC = "/slotlifter/replay_status"
TF_STATIC_TOPIC = "/tf_static"
IMAGE_TYPES = (messages.IMAGE, "sensor_msgs/msg/CompressedImage")
EXTRINSICS_SOURCES = ("rig", "tf_static")


class ReplayError(RuntimeError):
    """A replay that cannot start: the topic config, the rig or the bag do not fit together."""


class DropReason(enum.Enum):
    INCOMPLETE_SYNC = "incomplete sync"
    DECODE_ERROR = "decode error"
    BAD_CALIBRATION = "bad calibration"
    REJECTED = "rejected by perception"


# --- topic config -------------------------------------------------------------------------------


@dataclass(frozen=True)
class CameraTopics:
    """Where one camera's data is in the bag.

    name: the camera's rig-file name. image_topic: sensor_msgs/Image or CompressedImage (the
    type is read from the bag). camera_info_topic: sensor_msgs/CameraInfo; None = use the rig
    file's intrinsics. depth_topic: sensor_msgs/Image, 16UC1 millimetres or 32FC1 metres,
    registered to the colour image (an RGB-D camera's aligned depth); None = RGB only.
    """

    name: str
    image_topic: str
    camera_info_topic: str | None
    depth_topic: str | None = None

    def to_dict(self) -> dict[str, str]:
        optional = {"camera_info": self.camera_info_topic, "depth": self.depth_topic}
        return {"image": self.image_topic, **{key: topic for key, topic in optional.items() if topic}}


@dataclass(frozen=True)
class TopicConfig:
    """Which bag topics replay reads. YAML::

        extrinsics: tf_static     # or rig: camera poses from /tf_static or from the rig file
        cameras:
          cam0: {image: /cam0/image_raw, camera_info: /cam0/camera_info, depth: /cam0/depth/image_rect}
    """

    cameras: tuple[CameraTopics, ...]
    extrinsics: str = "rig"

    def __post_init__(self) -> None:
        if not self.cameras:
            raise ValueError("topic config names no cameras")
        if self.extrinsics not in EXTRINSICS_SOURCES:
            raise ValueError(f"topic config: extrinsics must be one of {EXTRINSICS_SOURCES}, got {self.extrinsics!r}")

    @property
    def camera_names(self) -> tuple[str, ...]:
        return tuple(camera.name for camera in self.cameras)

    def to_yaml(self) -> str:
        cameras = {camera.name: camera.to_dict() for camera in self.cameras}
        return yaml.safe_dump({"extrinsics": self.extrinsics, "cameras": cameras}, sort_keys=False)


def load_topic_config(path: str | Path) -> TopicConfig:
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ReplayError(f"{path}: cannot read the topic config: {error}") from None
    if not isinstance(document, dict) or not isinstance(document.get("cameras"), dict):
        raise ReplayError(f"{path}: expected a mapping with 'cameras: {{name: {{image: ..., camera_info: ...}}}}'")
    if unknown := sorted(set(document) - {"cameras", "extrinsics"}):
        raise ReplayError(f"{path}: unknown key(s) {unknown}; known: cameras, extrinsics")
    cameras = []
    for name, entry in document["cameras"].items():
        if not isinstance(entry, dict) or not isinstance(entry.get("image"), str):
            raise ReplayError(f"{path}: camera {name!r} needs an 'image' topic")
        if unknown := sorted(set(entry) - {"image", "camera_info", "depth"}):
            raise ReplayError(f"{path}: camera {name!r}: unknown key(s) {unknown}; known: image, camera_info, depth")
        cameras.append(CameraTopics(str(name), entry["image"], entry.get("camera_info"), entry.get("depth")))
    try:
        return TopicConfig(tuple(cameras), document.get("extrinsics", "rig"))
    except ValueError as error:
        raise ReplayError(f"{path}: {error}") from None


# --- inspect ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BagInspection:
    """What `--inspect` reports: every topic, and a topic config guessed from them (None if no camera)."""

    path: Path
    ros_version: int
    topics: tuple[TopicSummary, ...]
    proposal: TopicConfig | None

    def format(self) -> str:
        width = max([len(t.name) for t in self.topics] + [5])
        lines = [f"{self.path} (ROS {self.ros_version})", f"{'topic':<{width}}  {'type':<36} {'count':>7} {'rate Hz':>8}"]
        lines += [f"{t.name:<{width}}  {t.msgtype:<36} {t.count:>7} {t.rate_hz:>8.2f}" for t in self.topics]
        if self.proposal is None:
            lines.append("\nno image topics: cannot propose a topic config")
        else:
            lines.append("\nproposed topic config (check the camera names against your rig file):\n")
            lines.append(self.proposal.to_yaml())
        return "\n".join(lines)


def inspect_bag(path: str | Path) -> BagInspection:
    with BagReader(path, messages.typestore()) as bag:
        topics = bag.summarize()
        return BagInspection(Path(path), bag.ros_version, topics, propose_topic_config(topics))


def propose_topic_config(topics: tuple[TopicSummary, ...]) -> TopicConfig | None:
    """Pair every image topic with the CameraInfo topic in the same namespace, and with the depth
    image below it (/cam0/depth/...); name the camera after it."""
    infos = {t.name.rsplit("/", 1)[0]: t.name for t in topics if t.msgtype == messages.CAMERA_INFO}
    depths = {t.name.split("/depth/")[0]: t.name for t in topics if t.msgtype == messages.IMAGE and _is_depth_topic(t.name)}
    cameras = []
    for topic in topics:
        if topic.msgtype not in IMAGE_TYPES or _is_output_topic(topic.name) or _is_depth_topic(topic.name):
            continue
        namespace = topic.name.rsplit("/", 1)[0]
        # /cam0/image_raw/compressed lives one level below its camera_info
        if namespace not in infos and namespace.rsplit("/", 1)[0] in infos:
            namespace = namespace.rsplit("/", 1)[0]
        name = namespace.strip("/").split("/")[-1] or topic.name.strip("/").replace("/", "_")
        if name not in {c.name for c in cameras}:
            cameras.append(CameraTopics(name, topic.name, infos.get(namespace), depths.get(namespace)))
    if not cameras:
        return None
    extrinsics = "tf_static" if any(t.name == TF_STATIC_TOPIC for t in topics) else "rig"
    return TopicConfig(tuple(cameras), extrinsics)


def _is_output_topic(name: str) -> bool:
    return name.startswith("/slotlifter/")


def _is_depth_topic(name: str) -> bool:
    return "/depth/" in name


# --- replay -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReplayOptions:
    """One replay run.

    rate: None = as fast as possible; X = X times the recorded speed (1.0 = as recorded).
    params: the node's parameters: sync slop/queue/timeout/min cameras, output topic names,
        label encoding; the same file the live node is started with.
    passthrough: also write each frame set's input messages (images, camera_info, /tf_static).
    ply_dir: one PLY per object per frame set; panel_dir: one PNG mask panel per frame set.
    """

    bag: Path
    topics: TopicConfig
    rig: Rig
    out: Path
    rate: float | None = None
    resume: bool = False
    storage: str = "mcap"
    params: NodeParams = field(default_factory=NodeParams)
    passthrough: bool = False
    ply_dir: Path | None = None
    panel_dir: Path | None = None
    segments: SegmentPolicy = field(default_factory=SegmentPolicy)
    progress: bool = True


@dataclass(frozen=True)
class FrameSetRecord:
    """How one input frame set ended. sequence: the synchroniser's id, -1 for a set that never
    formed; dropped: None when processed; detail: why (cameras, the error)."""

    stamp_ns: int
    sequence: int
    cameras: tuple[str, ...]
    dropped: DropReason | None
    detail: str = ""
    num_objects: int = 0

    @property
    def key(self) -> tuple[int, int]:
        """Identifies the frame set across runs over the same bag (the sync is deterministic)."""
        return self.sequence, self.stamp_ns


@dataclass(frozen=True)
class ReplaySummary:
    """The account of one run (frame sets already in a resumed output count as `already_done`).

    pipeline_s: time inside Perception.process; waiting_s: sleeping for `rate`; total_s: wall time.
    """

    records: tuple[FrameSetRecord, ...]
    already_done: int
    pipeline_s: float
    waiting_s: float
    total_s: float
    stop_signal: int | None = None
    """The signal (SIGINT, SIGTERM) that stopped the replay early; None if it ran to the end."""
    images_without_depth: int = 0
    """Colour images of cameras with a depth topic that went on without depth (none within the
    slop, or it did not decode)."""

    @property
    def interrupted(self) -> bool:
        return self.stop_signal is not None

    @property
    def exit_code(self) -> int:
        """The shell's convention: 128 + the signal that stopped the replay, 0 if it ran to the end."""
        return 0 if self.stop_signal is None else 128 + self.stop_signal

    @property
    def found(self) -> int:
        return len(self.records) + self.already_done

    @property
    def processed(self) -> int:
        return sum(record.dropped is None for record in self.records)

    def dropped(self, reason: DropReason) -> int:
        return sum(record.dropped is reason for record in self.records)

    @property
    def objects_per_frame_set(self) -> tuple[int, ...]:
        return tuple(record.num_objects for record in self.records if record.dropped is None)

    @property
    def overhead(self) -> float:
        """Replay's own time as a fraction of the pipeline's (reading, decoding, sync, writing)."""
        return (self.total_s - self.waiting_s - self.pipeline_s) / self.pipeline_s if self.pipeline_s else float("nan")

    def format(self) -> str:
        counts = self.objects_per_frame_set
        lines = [
            f"frame sets found: {self.found}" + (f" ({self.already_done} already in the output)" if self.already_done else ""),
            f"  processed: {self.processed}",
            *(f"  dropped, {reason.value}: {self.dropped(reason)}" for reason in DropReason),
            "objects per frame set: " + (f"mean {np.mean(counts):.2f}, min {min(counts)}, max {max(counts)}" if counts else "-"),
            f"time: {self.total_s:.1f} s, of which pipeline {self.pipeline_s:.1f} s and rate waiting {self.waiting_s:.1f} s",
        ]
        if self.images_without_depth:
            lines.append(f"images without depth (none within the slop, or it did not decode): {self.images_without_depth}")
        drops = [r for r in self.records if r.dropped is not None]
        lines += [f"  dropped stamp {r.stamp_ns} ({', '.join(r.cameras)}): {r.dropped.value}: {r.detail}" for r in drops[:20]]
        if len(drops) > 20:
            lines.append(f"  ... and {len(drops) - 20} more (all in {STATUS_TOPIC})")
        if self.interrupted:
            lines.append("INTERRUPTED: the output holds everything processed so far; rerun with --resume to finish")
        return "\n".join(lines)


def replay(options: ReplayOptions, perception) -> ReplaySummary:
    """Replay `options.bag` through `perception` (anything with `process(FrameSet) -> SceneObjects`)."""
    with BagReader(options.bag, messages.typestore()) as bag, StopRequest("finishing this frame set") as stop:
        run = _Run(options, perception, bag, stop)
        try:
            run.execute()
        finally:
            run.writer.close()
        return run.summary()


@dataclass
class _Pending:
    """An image not yet in a frame set: the message, and why it cannot be (None = waiting for sync)."""

    camera: str
    stamp_ns: int
    message: BagMessage
    failure: tuple[DropReason, str] | None = None
    depth_message: BagMessage | None = None


class _Run:
    """The state of one replay: the bag, the synchroniser, the output, the account."""

    def __init__(self, options: ReplayOptions, perception, bag: BagReader, stop: StopRequest) -> None:
        self.options, self.perception, self.bag, self.stop = options, perception, bag, stop
        self.params = options.params
        self.topic_of = {c.name: c for c in options.topics.cameras}
        self.image_camera = {c.image_topic: c.name for c in options.topics.cameras}
        # what an image waits for besides itself (see _on_image_arrival)
        self.companions = {c.name: tuple(kind for kind, topic in (("camera_info", c.camera_info_topic), ("depth", c.depth_topic)) if topic)
                           for c in options.topics.cameras}
        self.types = bag.topic_types()
        self._check_topics()
        self.tf_messages = self._read_tf_static() if options.topics.extrinsics == "tf_static" or options.passthrough else []
        self.frame_poses = ros_codecs.resolve_frames([t for m in self.tf_messages for t in m.message.transforms], options.rig.frame_id)
        self.camera_infos: dict[str, BagMessage] = {}
        self.waiting: dict[str, BagMessage] = {}
        slop_ns = int(self.params.sync_slop_s * 1e9)
        self.depths = {c.name: DepthBuffer(self.params.sync_queue_size, slop_ns) for c in options.topics.cameras if c.depth_topic}
        # per camera, the newest stamp seen on each of its camera_info and depth topics
        self.companion_stamps: dict[str, dict[str, int]] = {c.name: {} for c in options.topics.cameras}
        self.images_without_depth = 0
        self.sync = ApproximateTimeSync(SyncConfig(
            cameras=options.topics.camera_names, slop_ns=slop_ns, queue_size=self.params.sync_queue_size,
            camera_timeout_ns=int(self.params.camera_timeout_s * 1e9),
            min_cameras=min(self.params.min_cameras, len(options.topics.cameras)), frame_id=options.rig.frame_id,
        ))
        self.pending: list[_Pending] = []
        self.done = _records_in(options.out) if options.resume else set()
        self.writer = ResultBagWriter(options.out, messages.typestore(), storage=options.storage, policy=options.segments, resume=options.resume)
        self._declare_output_topics()
        self.records: list[FrameSetRecord] = []
        self.already_done = 0
        self.pipeline_s = self.waiting_s = 0.0
        self.started = time.perf_counter()

    # --- set-up ---

    def _check_topics(self) -> None:
        where = self.options.bag
        for camera in self.options.topics.cameras:
            if camera.name not in self.options.rig.camera_names and self.options.topics.extrinsics == "rig":
                raise ReplayError(f"topic config camera {camera.name!r} is not in rig {self.options.rig.name!r} ({list(self.options.rig.camera_names)})")
            for topic, expected in ((camera.image_topic, IMAGE_TYPES), (camera.camera_info_topic, (messages.CAMERA_INFO,)),
                                    (camera.depth_topic, (messages.IMAGE,))):
                if topic is None:
                    continue
                if topic not in self.types:
                    raise ReplayError(f"{where}: camera {camera.name!r}: topic {topic} is not in the bag (run --inspect to list its topics)")
                if self.types[topic] not in expected:
                    raise ReplayError(f"{where}: camera {camera.name!r}: topic {topic} has message type {self.types[topic]}, expected {' or '.join(expected)}")
            if camera.camera_info_topic is None and self.options.topics.extrinsics == "tf_static":
                raise ReplayError(f"camera {camera.name!r}: extrinsics from /tf_static need a camera_info topic (its frame_id names the camera's tf frame)")
        if self.options.topics.extrinsics == "tf_static" and TF_STATIC_TOPIC not in self.types:
            raise ReplayError(f"{where}: the topic config takes extrinsics from {TF_STATIC_TOPIC}, which the bag does not have")

    def _read_tf_static(self) -> list[BagMessage]:
        if TF_STATIC_TOPIC not in self.types:
            return []
        return list(self.bag.messages([TF_STATIC_TOPIC]))

    def _declare_output_topics(self) -> None:
        p = self.params
        for topic, msgtype in ((p.objects_topic, messages.SLOT_OBJECT_ARRAY), (p.cloud_topic, messages.POINT_CLOUD2),
                               (p.detections_topic, messages.DETECTION3D_ARRAY), (p.markers_topic, messages.MARKER_ARRAY)):
            self.writer.add_topic(_absolute(topic), msgtype)
        for camera in self.options.topics.camera_names:
            self.writer.add_topic(self._labels_topic(camera), messages.IMAGE)
        self.writer.add_topic(STATUS_TOPIC, messages.DIAGNOSTIC_ARRAY)
        if self.options.passthrough:
            for topic in self._input_topics() + ([TF_STATIC_TOPIC] if self.tf_messages else []):
                self.writer.add_topic(topic, self.types[topic], self.bag.typestore if self.bag.ros_version == 2 else None)

    def _labels_topic(self, camera: str) -> str:
        return _absolute(self.params.labels_topic.format(camera=camera))

    def _input_topics(self) -> list[str]:
        return [t for c in self.options.topics.cameras for t in (c.image_topic, c.camera_info_topic, c.depth_topic) if t]

    # --- the loop ---

    def execute(self) -> None:
        from tqdm import tqdm

        cameras = self.options.topics.cameras
        info_camera = {c.camera_info_topic: c.name for c in cameras if c.camera_info_topic}
        depth_camera = {c.depth_topic: c.name for c in cameras if c.depth_topic}
        counts = self.bag.message_counts()
        total = sum(counts[topic] for topic in self.image_camera)
        with tqdm(desc="replay", unit="img", disable=not self.options.progress, total=total) as progress:
            for message in self._paced(self.bag.messages(self._input_topics())):
                if message.topic in info_camera:
                    self.camera_infos[info_camera[message.topic]] = message
                    self._on_companion(info_camera[message.topic], "camera_info", message)
                    continue
                if message.topic in depth_camera:
                    self.depths[depth_camera[message.topic]].add(message, messages.stamp_ns(message.message.header))
                    self._on_companion(depth_camera[message.topic], "depth", message)
                    continue
                self._on_image_arrival(self.image_camera[message.topic], message)
                progress.update(1)
                progress.set_postfix(done=len(self.records) + self.already_done, refresh=False)
                if self.stop.requested:
                    return  # what still waits for its partners is the resumed run's to process
        for camera, image in sorted(self.waiting.items(), key=lambda item: item[1].log_time_ns):
            self._on_image(camera, image)
        self._flush_orphans(before_ns=None)

    def _on_companion(self, camera: str, kind: str, message: BagMessage) -> None:
        self.companion_stamps[camera][kind] = messages.stamp_ns(message.message.header)
        self._release_if_complete(camera)

    def _on_image_arrival(self, camera: str, image: BagMessage) -> None:
        """Drivers publish an image, its camera_info and its depth at the same moment, in any
        order: an image waits until its camera's camera_info and depth of its stamp (or later)
        have arrived, or until its next image does."""
        if camera in self.waiting:
            self._on_image(camera, self.waiting.pop(camera))
        self.waiting[camera] = image
        self._release_if_complete(camera)

    def _release_if_complete(self, camera: str) -> None:
        waiting = self.waiting.get(camera)
        if waiting is None:
            return
        stamp = messages.stamp_ns(waiting.message.header)
        if all(self.companion_stamps[camera].get(kind, -1) >= stamp for kind in self.companions[camera]):
            self._on_image(camera, self.waiting.pop(camera))

    def _paced(self, stream: Iterator[BagMessage]) -> Iterator[BagMessage]:
        """The messages, at `rate` times their recorded speed if a rate is set."""
        first_log = wall_start = None
        for message in stream:
            if self.options.rate:
                if first_log is None:
                    first_log, wall_start = message.log_time_ns, time.perf_counter()
                due = wall_start + (message.log_time_ns - first_log) / 1e9 / self.options.rate
                delay = due - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                    self.waiting_s += delay
            yield message

    def _on_image(self, camera: str, message: BagMessage) -> None:
        stamp = messages.stamp_ns(message.message.header)
        pending = _Pending(camera, stamp, message, depth_message=self.depths[camera].take(stamp) if camera in self.depths else None)
        self.pending.append(pending)
        try:
            frame = CameraFrame(self._decode(camera, message), self._camera(camera, message), stamp, self._depth(camera, pending))
            _check_size(frame, f"camera {camera!r} image at stamp {stamp}")
        except _Unusable as failure:
            pending.failure = (failure.reason, str(failure))
            return
        frame_set = self.sync.add(frame)
        if frame_set is not None:
            self._on_frame_set(frame_set)

    def _decode(self, camera: str, message: BagMessage) -> np.ndarray:
        where = f"camera {camera!r} {message.topic} at {message.log_time_ns} ns"
        try:
            if message.msgtype == messages.IMAGE:
                return ros_codecs.image_to_rgb(message.message, where)
            return ros_codecs.compressed_to_rgb(message.message, where)
        except ros_codecs.RosDecodeError as error:
            raise _Unusable(DropReason.DECODE_ERROR, str(error)) from None

    def _depth(self, camera: str, pending: _Pending) -> np.ndarray | None:
        """The image's depth in metres; None (the frame goes on without depth, as in the live
        node) when none came within the slop or it does not decode."""
        if camera not in self.depths:
            return None
        message = pending.depth_message
        try:
            if message is not None:
                return ros_codecs.image_to_depth(message.message, f"camera {camera!r} {message.topic} at {message.log_time_ns} ns")
        except ros_codecs.RosDecodeError as error:
            log.warning("%s; the image at stamp %d goes without depth", error, pending.stamp_ns)
        self.images_without_depth += 1
        return None

    def _camera(self, camera: str, image: BagMessage) -> Camera:
        """The camera as it was when `image` was taken: latest camera_info + pose."""
        topics = self.topic_of[camera]
        if topics.camera_info_topic is None:
            return self.options.rig.camera(camera)
        info = self.camera_infos.get(camera)
        if info is None:
            raise _Unusable(DropReason.BAD_CALIBRATION, f"camera {camera!r}: no camera_info on {topics.camera_info_topic} before this image")
        where = f"camera {camera!r} {topics.camera_info_topic}"
        pose = self._pose(camera, info, where)
        try:
            return ros_codecs.camera_info_to_camera(info.message, camera, pose, where)
        except ros_codecs.RosDecodeError as error:
            raise _Unusable(DropReason.BAD_CALIBRATION, str(error)) from None

    def _pose(self, camera: str, info: BagMessage, where: str) -> np.ndarray:
        if self.options.topics.extrinsics == "rig":
            return self.options.rig.camera(camera).cam_to_world
        frame = str(info.message.header.frame_id).lstrip("/")
        if frame not in self.frame_poses:
            raise _Unusable(DropReason.BAD_CALIBRATION, f"{where}: frame {frame!r} is not connected to {self.options.rig.frame_id!r} in {TF_STATIC_TOPIC}")
        return self.frame_poses[frame]

    def _on_frame_set(self, frame_set: FrameSet) -> None:
        members = [p for p in self.pending if p.failure is None and frame_set.frames.get(p.camera) is not None and frame_set.frames[p.camera].stamp_ns == p.stamp_ns]
        for member in members:
            self.pending.remove(member)
        stamps = {camera: frame.stamp_ns for camera, frame in frame_set.frames.items()}
        # the synchroniser forgets what is at or before the stamps it matched; the rest can
        # no longer reach slop of any image still to come
        oldest_usable = min(stamps.values()) - int(self.params.sync_slop_s * 1e9)
        for pending in self.pending:
            if pending.failure is None and (pending.stamp_ns <= stamps.get(pending.camera, -1) or pending.stamp_ns < oldest_usable):
                pending.failure = (DropReason.INCOMPLETE_SYNC, "")
        self._flush_orphans(before_ns=oldest_usable)
        record = FrameSetRecord(frame_set.stamp_ns, frame_set.sequence, tuple(frame_set.frames), None)
        if record.key in self.done:
            self.already_done += 1
            return
        self._process(frame_set, record, [message for m in members for message in (m.message, m.depth_message) if message])

    def _process(self, frame_set: FrameSet, record: FrameSetRecord, inputs: list[BagMessage]) -> None:
        from slotlifter_node.perception.inputs import PerceptionInputError

        start = time.perf_counter()
        try:
            scene = self.perception.process(frame_set)
        except PerceptionInputError as error:
            self._finish(replace(record, dropped=DropReason.REJECTED, detail=str(error)), inputs)
            return
        finally:
            self.pipeline_s += time.perf_counter() - start
        self._write_results(scene)
        if self.options.panel_dir is not None:
            _write_mask_panel(self.options.panel_dir / f"frameset{scene.sequence:06d}.png", frame_set, scene)
        self._finish(replace(record, num_objects=len(scene.objects)), inputs)

    def _flush_orphans(self, before_ns: int | None) -> None:
        """Group failed/unmatched images older than `before_ns` (all if None) into dropped frame sets."""
        orphans = sorted((p for p in self.pending if p.failure is not None and (before_ns is None or p.stamp_ns < before_ns)), key=lambda p: p.stamp_ns)
        if before_ns is None:
            orphans += [p for p in self.pending if p.failure is None]  # the bag ended before they matched
            for pending in orphans:
                pending.failure = pending.failure or (DropReason.INCOMPLETE_SYNC, "")
            orphans.sort(key=lambda p: p.stamp_ns)
        for pending in orphans:
            self.pending.remove(pending)
        for group in _group_by_stamp(orphans, int(self.params.sync_slop_s * 1e9)):
            record = self._drop_record(group)
            if record.key in self.done:
                self.already_done += 1
            else:
                self._finish(record, [p.message for p in group])

    def _drop_record(self, group: list[_Pending]) -> FrameSetRecord:
        """The worst cause wins: a decode error or bad calibration explains the incomplete sync."""
        failures = [p.failure for p in group if p.failure[0] is not DropReason.INCOMPLETE_SYNC]
        cameras = tuple(dict.fromkeys(p.camera for p in group))
        stamp = sum(p.stamp_ns for p in group) // len(group)
        if failures:
            reason = DropReason.DECODE_ERROR if any(f[0] is DropReason.DECODE_ERROR for f in failures) else DropReason.BAD_CALIBRATION
            return FrameSetRecord(stamp, -1, cameras, reason, "; ".join(f[1] for f in failures))
        missing = [c for c in self.options.topics.camera_names if c not in cameras]
        detail = f"no match within {self.params.sync_slop_s} s slop for camera(s) {', '.join(missing) or '(all present, but not within the slop)'}"
        return FrameSetRecord(stamp, -1, cameras, DropReason.INCOMPLETE_SYNC, detail)

    # --- output ---

    def _write_results(self, scene: SceneObjects) -> None:
        p, stamp = self.params, scene.stamp_ns
        self.writer.write(_absolute(p.objects_topic), stamp, messages.slot_object_array(scene, p.label_encoding))
        self.writer.write(_absolute(p.cloud_topic), stamp, messages.point_cloud(scene.objects, stamp, scene.frame_id))
        self.writer.write(_absolute(p.detections_topic), stamp, messages.detections(scene))
        self.writer.write(_absolute(p.markers_topic), stamp, messages.markers(scene))
        for camera, labels in scene.labels.items():
            self.writer.write(self._labels_topic(camera), stamp, messages.label_image(labels, stamp, camera, p.label_encoding))
        if self.options.ply_dir is not None:
            _write_plys(self.options.ply_dir, scene)

    def _finish(self, record: FrameSetRecord, inputs: list[BagMessage]) -> None:
        """The frame set's status record (and its inputs, when passing through): then it counts as done."""
        if self.options.passthrough:
            self._write_inputs(inputs)
        self.writer.write(STATUS_TOPIC, record.stamp_ns, _status_message(record))
        self.writer.end_frame_set()
        self.records.append(record)

    def _write_inputs(self, inputs: list[BagMessage]) -> None:
        """The frame set's images (and depth images) with the camera_info they were decoded with;
        /tf_static once per run."""
        if not self.records:
            for message in self.tf_messages:
                self._pass_through(message, message.log_time_ns)
        for message in inputs:
            self._pass_through(message, message.log_time_ns)
            camera = self.image_camera.get(message.topic)  # None for depth images
            if camera in self.camera_infos:
                self._pass_through(self.camera_infos[camera], message.log_time_ns)

    def _pass_through(self, message: BagMessage, log_time_ns: int) -> None:
        # ROS 1 bytes become CDR through the ROS 2 definitions of the same types (which then
        # describe them in the output); rosbags' conversion expects a Header without ROS 1's seq
        data = message.rawdata if self.bag.ros_version == 2 else messages.typestore().ros1_to_cdr(message.rawdata, message.msgtype)
        self.writer.write_serialized(message.topic, log_time_ns, data)

    def summary(self) -> ReplaySummary:
        return ReplaySummary(tuple(self.records), self.already_done, self.pipeline_s, self.waiting_s,
                             time.perf_counter() - self.started, self.stop.signum, self.images_without_depth)


class _Unusable(Exception):
    """An image that cannot join a frame set, and why."""

    def __init__(self, reason: DropReason, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason


def _check_size(frame: CameraFrame, where: str) -> None:
    height, width = frame.image.shape[:2]
    if (width, height) != (frame.camera.width, frame.camera.height):
        raise _Unusable(DropReason.BAD_CALIBRATION, f"{where}: image is {width}x{height} but its calibration is {frame.camera.width}x{frame.camera.height}")


def _group_by_stamp(pending: list[_Pending], slop_ns: int) -> Iterator[list[_Pending]]:
    """Stamp-sorted images -> runs whose stamps lie within `slop_ns` of the run's first."""
    group: list[_Pending] = []
    for item in pending:
        if group and item.stamp_ns - group[0].stamp_ns > slop_ns:
            yield group
            group = []
        group.append(item)
    if group:
        yield group


def _absolute(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


# --- status records: the wire form of FrameSetRecord --------------------------------------------

_PROCESSED = "processed"


def _status_message(record: FrameSetRecord):
    values = {"sequence": str(record.sequence), "stamp_ns": str(record.stamp_ns), "cameras": ",".join(record.cameras),
              "outcome": record.dropped.value if record.dropped else _PROCESSED, "objects": str(record.num_objects)}
    status = messages.new_message(
        "diagnostic_msgs/msg/DiagnosticStatus", level=1 if record.dropped else 0, name="slotlifter replay: frame set",
        message=record.detail or (record.dropped.value if record.dropped else _PROCESSED), hardware_id="slotlifter_replay",
        values=[messages.new_message("diagnostic_msgs/msg/KeyValue", key=k, value=v) for k, v in values.items()],
    )
    return messages.new_message(messages.DIAGNOSTIC_ARRAY, header=messages.header(record.stamp_ns, ""), status=[status])


def read_status_records(bag_path: str | Path) -> list[FrameSetRecord]:
    """The frame-set records of a result bag (what `--resume` and the tests read back)."""
    records = []
    with BagReader(bag_path, messages.typestore()) as bag:
        if STATUS_TOPIC not in bag.topic_types():
            return []
        for message in bag.messages([STATUS_TOPIC]):
            status = message.message.status[0]
            values = {kv.key: kv.value for kv in status.values}
            outcome = values["outcome"]
            records.append(FrameSetRecord(
                stamp_ns=int(values["stamp_ns"]), sequence=int(values["sequence"]),
                cameras=tuple(c for c in values["cameras"].split(",") if c),
                dropped=None if outcome == _PROCESSED else DropReason(outcome),
                detail="" if outcome == _PROCESSED or status.message == outcome else status.message,
                num_objects=int(values["objects"]),
            ))
    return records


def _records_in(out: Path) -> set[tuple[int, int]]:
    if not (out / "metadata.yaml").exists():
        return set()
    try:
        return {record.key for record in read_status_records(out)}
    except BagError as error:
        raise ReplayError(f"{out}: cannot resume: {error}") from None


# --- optional files -------------------------------------------------------------------------------


def _write_plys(folder: Path, scene: SceneObjects) -> None:
    import open3d as o3d

    folder.mkdir(parents=True, exist_ok=True)
    for obj in scene.objects:
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(obj.points, dtype=np.float64)))
        cloud.colors = o3d.utility.Vector3dVector(np.asarray(obj.colors, dtype=np.float64) / 255.0)
        o3d.io.write_point_cloud(str(folder / f"frameset{scene.sequence:06d}_track{obj.track_id:03d}.ply"), cloud)


def _write_mask_panel(path: Path, frame_set: FrameSet, scene: SceneObjects) -> None:
    """One PNG: per camera (row) its image | its label image coloured by track id."""
    from slotlifter_node.training.visualize import colour_labels, save_png

    rows = [np.concatenate([frame.image, colour_labels(scene.labels[name].astype(np.int64))], axis=1)
            for name, frame in frame_set.frames.items() if name in scene.labels]
    width = max(row.shape[1] for row in rows)
    rows = [np.pad(row, ((0, 0), (0, width - row.shape[1]), (0, 0))) for row in rows]
    save_png(path, np.concatenate(rows, axis=0))
