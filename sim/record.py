"""`slotlifter sim record`: a bag as a robot records it, from the live simulated rig.

Topics (ROS conventions, as camera drivers and `ros2 bag record` leave them):
    /tf_static                       world -> rig -> <camera> (optical frames, REP 103)
    /<camera>/image_raw              sensor_msgs/Image rgb8 (or .../image_raw/compressed, jpeg)
    /<camera>/camera_info            sensor_msgs/CameraInfo, header.frame_id = <camera>
    /<camera>/depth/image_rect       sensor_msgs/Image 32FC1 metres, registered to the colour
                                     image (only when the live rig renders depth)
    /sim/ground_truth                slotlifter_msgs/SlotObjectArray: the true objects (id =
                                     simulator object id, cloud = mesh surface samples, label
                                     masks = instance images); a real robot has no such topic

Each message is logged a fixed transport latency after its header stamp, in log-time order.
Formats: ROS 2 mcap or sqlite3 (a bag folder, the layout `ros2 bag record` writes) and ROS 1
(.bag; standard types carry ROS 1's own definitions and md5 sums, so rosbag tools accept them).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import islice
from pathlib import Path

import numpy as np

from slotlifter_node import messages, ros_codecs
from slotlifter_node.frames import FrameSet, ObjectResult, SceneObjects
from slotlifter_node.geometry.rig import Rig
from slotlifter_node.transport.bag import ResultBagWriter, SegmentPolicy
from slotlifter_sim.live import GroundTruth, LiveRigConfig, LiveSimRig

FORMATS = ("mcap", "sqlite3", "ros1")
GROUND_TRUTH_TOPIC = "/sim/ground_truth"
TF_STATIC = "/tf_static"
RIG_FRAME = "rig"
LOG_LATENCY_NS = 8_000_000  # driver + middleware delay between capture stamp and bag log time
TRUTH_POINTS_PER_OBJECT = 400


@dataclass(frozen=True)
class RecordConfig:
    """One recording. live: the simulated rig's settings (rate, size, scene script, seed)."""

    out: Path
    bag_format: str = "mcap"
    frame_sets: int = 20
    compressed: bool = False
    """jpeg CompressedImage topics instead of raw rgb8 Images."""
    live: LiveRigConfig = field(default_factory=lambda: LiveRigConfig(rate_hz=10.0, realtime=False, with_depth=False))
    """10 Hz like a robot's cameras; rendered as fast as it goes, stamps spaced as if live."""

    def __post_init__(self) -> None:
        if self.bag_format not in FORMATS:
            raise ValueError(f"RecordConfig.bag_format must be one of {FORMATS}, got {self.bag_format!r}")
        if self.frame_sets < 1:
            raise ValueError(f"RecordConfig.frame_sets must be >= 1, got {self.frame_sets}")


def image_topic(camera: str, compressed: bool) -> str:
    return f"/{camera}/image_raw" + ("/compressed" if compressed else "")


def camera_info_topic(camera: str) -> str:
    return f"/{camera}/camera_info"


def depth_topic(camera: str) -> str:
    return f"/{camera}/depth/image_rect"


def record(rig: Rig, config: RecordConfig, progress: bool = True) -> Path:
    """Record `config.frame_sets` frame sets of the live rig; returns the bag's path."""
    from tqdm import tqdm

    live = LiveSimRig(rig, config.live)
    sink = _Ros1Sink(config.out) if config.bag_format == "ros1" else _Ros2Sink(config.out, config.bag_format)
    try:
        frame_sets = islice(live, config.frame_sets)
        for frame_set in tqdm(frame_sets, total=config.frame_sets, desc="sim record", unit="frame set", disable=not progress):
            if frame_set.sequence == 0:
                sink.write_all([_tf_static(live.rig, frame_set.stamp_ns)])
            sink.write_all(sorted(_frame_set_messages(frame_set, live.truth(frame_set.sequence), config.compressed), key=lambda m: m[0]))
    finally:
        sink.close()
    return config.out


def _tf_static(rig: Rig, stamp_ns: int):
    """(log time, topic, message) of the rig's static transforms: world -> rig -> each camera."""
    world_to_rig = np.linalg.inv(rig.rig_to_world)
    transforms = [ros_codecs.matrix_to_transform_stamped(rig.rig_to_world, rig.frame_id, RIG_FRAME, stamp_ns)]
    transforms += [ros_codecs.matrix_to_transform_stamped(world_to_rig @ camera.cam_to_world, RIG_FRAME, camera.name, stamp_ns) for camera in rig.cameras]
    return stamp_ns, TF_STATIC, messages.new_message("tf2_msgs/msg/TFMessage", transforms=transforms)


def _frame_set_messages(frame_set: FrameSet, truth: GroundTruth, compressed: bool):
    """(log time, topic, message) of one frame set: per camera image + camera_info (+ depth), then the truth."""
    for name, frame in frame_set.frames.items():
        log_time = frame.stamp_ns + LOG_LATENCY_NS
        image = ros_codecs.rgb_to_compressed(frame.image, frame.stamp_ns, name) if compressed else messages.camera_image(frame)
        yield log_time, image_topic(name, compressed), image
        yield log_time, camera_info_topic(name), messages.camera_info(frame.camera, frame.stamp_ns)
        if frame.depth is not None:
            yield log_time, depth_topic(name), messages.depth_image(frame.depth, frame.stamp_ns, name)
    yield frame_set.stamp_ns + LOG_LATENCY_NS, GROUND_TRUTH_TOPIC, messages.slot_object_array(_truth_scene(frame_set, truth))


def _truth_scene(frame_set: FrameSet, truth: GroundTruth) -> SceneObjects:
    """The ground truth in the node's own result type, so that results and truth compare directly."""
    labels = {name: image.astype(np.uint16) for name, image in truth.instance.items()}
    objects = tuple(_truth_object(record, labels, truth.sequence) for record in truth.objects)
    return SceneObjects(objects, None, labels, truth.stamp_ns, truth.sequence, frame_set.frame_id)


def _truth_object(record, labels: dict[str, np.ndarray], sequence: int) -> ObjectResult:
    import trimesh

    mesh = trimesh.Trimesh(record.world_vertices(), record.faces, process=False)
    points, _ = trimesh.sample.sample_surface(mesh, TRUTH_POINTS_PER_OBJECT, seed=sequence * 1000 + record.object_id)
    box = mesh.bounding_box_oriented
    colors = np.tile((np.asarray(record.color) * 255).round().astype(np.uint8), (len(points), 1))
    masks = {name: label == record.object_id for name, label in labels.items()}
    return ObjectResult(
        track_id=record.object_id, slot=0, points=points.astype(np.float32), colors=colors,
        point_confidence=np.ones(len(points), np.float32), masks=masks, centroid=points.mean(axis=0),
        box_center=box.primitive.transform[:3, 3].copy(), box_extent=np.asarray(box.primitive.extents, np.float64),
        box_rotation=box.primitive.transform[:3, :3].copy(), confidence=1.0,
        visible_cameras=tuple(name for name, mask in masks.items() if mask.any()),
    )


class _Ros2Sink:
    """A single-segment ROS 2 bag folder, `<out>/<out>_0.<ext>` + metadata.yaml."""

    def __init__(self, out: Path, storage: str) -> None:
        self.writer = ResultBagWriter(out, messages.typestore(), storage=storage, policy=SegmentPolicy(max_frame_sets=2**62, max_seconds=float("inf")))
        self.topics: set[str] = set()

    def write_all(self, items: list[tuple[int, str, object]]) -> None:
        for log_time, topic, message in items:
            if topic not in self.topics:
                self.writer.add_topic(topic, message.__msgtype__)
                self.topics.add(topic)
            self.writer.write(topic, log_time, message)
        self.writer.end_frame_set()

    def close(self) -> None:
        self.writer.close()


class _Ros1Sink:
    """A ROS 1 .bag: messages made as ROS 2 ones, converted byte-wise (adds the header's seq)."""

    def __init__(self, out: Path) -> None:
        from rosbags.rosbag1 import Writer

        if out.exists():
            raise FileExistsError(f"{out} exists already, not overwriting")
        self.writer = Writer(out)
        self.writer.open()
        self.typestore = _ros1_typestore()
        self.connections: dict[str, object] = {}

    def write_all(self, items: list[tuple[int, str, object]]) -> None:
        for log_time, topic, message in items:
            msgtype = message.__msgtype__
            if topic not in self.connections:
                self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=self.typestore)
            self.writer.write(self.connections[topic], log_time, messages.typestore().cdr_to_ros1(messages.serialize(message), msgtype))

    def close(self) -> None:
        self.writer.close()


def _ros1_typestore():
    """ROS 1 Noetic types + tf2_msgs (rosbags' Noetic store lacks it) + our custom types."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    store = get_typestore(Stores.ROS1_NOETIC)
    types = get_types_from_msg("geometry_msgs/TransformStamped[] transforms\n", "tf2_msgs/msg/TFMessage")
    for name, text in messages.custom_definitions().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store
