"""The node's wire contract: ROS 2 message types without ROS, and converters to and from them.

`msgs/msg/*.msg` is the one source of truth for our own types (package `slotlifter_msgs`);
they are registered with rosbags at run time, next to the standard Jazzy types rosbags ships
and the vision_msgs definitions below (rosbags does not ship vision_msgs). Every transport
publishes the CDR bytes made here, so the ROS 2, Zenoh and MCAP outputs are the same bytes.

Python mirrors of our .msg types are the frames.py dataclasses: SlotObjectArray <-> SceneObjects,
SlotObject <-> ObjectResult; `MIRROR_FIELDS` says which dataclass fields each .msg field carries
(a test keeps the two in step). Positions are metres in the frame set's `frame_id`; every
message made from one frame set carries that frame set's stamp.

Camera images are published with the camera's name as their header.frame_id: the rig file's
camera name is the name of its optical frame.
"""

from __future__ import annotations

import functools
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
from rosbags.typesys.store import Nodetype, Typestore

from slotlifter_node.frames import CameraFrame, ObjectResult, SceneObjects
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.conventions import intrinsics_to_opencv

if TYPE_CHECKING:
    from slotlifter_node.node.core import NodeDiagnostics

CUSTOM_PACKAGE = "slotlifter_msgs"

IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
POINT_CLOUD2 = "sensor_msgs/msg/PointCloud2"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
DETECTION3D_ARRAY = "vision_msgs/msg/Detection3DArray"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
SLOT_OBJECT = f"{CUSTOM_PACKAGE}/msg/SlotObject"
SLOT_OBJECT_ARRAY = f"{CUSTOM_PACKAGE}/msg/SlotObjectArray"

# vision_msgs 4.x (Jazzy) definitions, field for field; rosbags' typestores lack the package.
VISION_MSGS = {
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score\n",
    "vision_msgs/msg/ObjectHypothesisWithPose": "vision_msgs/ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n",
    "vision_msgs/msg/BoundingBox3D": "geometry_msgs/Pose center\ngeometry_msgs/Vector3 size\n",
    "vision_msgs/msg/Detection3D": (
        "std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\n"
        "vision_msgs/BoundingBox3D bbox\nstring id\n"
    ),
    "vision_msgs/msg/Detection3DArray": "std_msgs/Header header\nvision_msgs/Detection3D[] detections\n",
}

# .msg field -> the mirror dataclass fields it carries (SlotObject -> ObjectResult,
# SlotObjectArray -> SceneObjects). Dataclass fields not named here do not go on the wire:
# the background slot, per-object masks (in label_masks instead) and stage timings.
MIRROR_FIELDS = {
    SLOT_OBJECT: {
        "track_id": ("track_id",),
        "slot": ("slot",),
        "confidence": ("confidence",),
        "centroid": ("centroid",),
        "box_center": ("box_center", "box_rotation"),
        "box_size": ("box_extent",),
        "cloud": ("points", "colors", "point_confidence"),
        "visible_cameras": ("visible_cameras",),
    },
    SLOT_OBJECT_ARRAY: {
        "header": ("stamp_ns", "frame_id"),
        "sequence": ("sequence",),
        "objects": ("objects",),
        "camera_names": ("labels",),
        "label_masks": ("labels",),
        "missing_cameras": ("missing_cameras",),
    },
}
NOT_ON_WIRE = {SLOT_OBJECT: ("masks",), SLOT_OBJECT_ARRAY: ("background", "timings")}

LABEL_ENCODINGS = {"16UC1": np.uint16, "mono8": np.uint8}


def msg_dir() -> Path:
    """msgs/msg of the source tree, or where setup.py's data_files installed it."""
    for root in (Path(__file__).resolve().parent.parent, Path(sys.prefix) / "share" / "slotlifter_node"):
        candidate = root / "msgs" / "msg"
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError("msgs/msg not found next to the package nor under share/slotlifter_node")


def custom_definitions() -> dict[str, str]:
    """Our message type names -> their .msg text."""
    return {f"{CUSTOM_PACKAGE}/msg/{path.stem}": path.read_text() for path in sorted(msg_dir().glob("*.msg"))}


@functools.cache
def typestore() -> Typestore:
    """ROS 2 Jazzy types + vision_msgs + ours, ready for CDR (de)serialisation and RIHS01 hashes."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for name, text in {**VISION_MSGS, **custom_definitions()}.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def serialize(message: Any) -> bytes:
    """A message made here -> CDR bytes with the encapsulation header, as rmw publishes them."""
    return bytes(typestore().serialize_cdr(message, message.__msgtype__))


def deserialize(data: bytes, typename: str) -> Any:
    return typestore().deserialize_cdr(data, typename)


def type_hash(typename: str) -> str:
    """RIHS01 type hash (what rmw_zenoh puts in key expressions), e.g. 'RIHS01_f49f...'."""
    return typestore().hash_rihs01(typename)


def message_definition(typename: str) -> str:
    """The type's concatenated definition in the ros2msg form MCAP and Foxglove read."""
    return typestore().generate_msgdef(typename, ros_version=2)[0]


def new_message(typename: str, **fields: Any) -> Any:
    """A message of `typename` with `fields` set and every other field zero/empty."""
    store = typestore()
    _, field_defs = store.fielddefs[typename]
    values = {name: fields.pop(name) if name in fields else _zero(store, kind) for name, kind in field_defs}
    if fields:
        raise TypeError(f"{typename} has no field(s) {sorted(fields)}")
    return store.types[typename](**values)


def _zero(store: Typestore, kind: tuple) -> Any:
    node_type, detail = kind
    if node_type == Nodetype.NAME:
        return new_message(detail)
    if node_type == Nodetype.SEQUENCE:
        (element_type, element_detail), _ = detail
        is_number = element_type == Nodetype.BASE and element_detail[0] != "string"
        return np.zeros(0, dtype=_NUMPY_TYPES[element_detail[0]]) if is_number else []
    if node_type == Nodetype.ARRAY:
        (element_type, element_detail), length = detail
        if element_type == Nodetype.BASE and element_detail[0] != "string":
            return np.zeros(length, dtype=_NUMPY_TYPES[element_detail[0]])
        return [_zero(store, (element_type, element_detail)) for _ in range(length)]
    base = detail[0]
    return "" if base == "string" else False if base == "bool" else 0.0 if base.startswith("float") else 0


_NUMPY_TYPES = {
    "bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
    "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64,
}


# --- headers, poses ----------------------------------------------------------------------------

def header(stamp_ns: int, frame_id: str) -> Any:
    stamp = new_message("builtin_interfaces/msg/Time", sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000))
    return new_message("std_msgs/msg/Header", stamp=stamp, frame_id=frame_id)


def stamp_ns(message_header: Any) -> int:
    return int(message_header.stamp.sec) * 1_000_000_000 + int(message_header.stamp.nanosec)


def _point(xyz: np.ndarray) -> Any:
    x, y, z = (float(v) for v in xyz)
    return new_message("geometry_msgs/msg/Point", x=x, y=y, z=z)


def _vector3(xyz: np.ndarray) -> Any:
    x, y, z = (float(v) for v in xyz)
    return new_message("geometry_msgs/msg/Vector3", x=x, y=y, z=z)


def _pose(center: np.ndarray, rotation: np.ndarray) -> Any:
    from scipy.spatial.transform import Rotation

    rotation = np.asarray(rotation, dtype=np.float64)
    if np.linalg.det(rotation) < 0:
        # open3d may return a left-handed box frame; flipping one axis describes the same box.
        rotation = rotation * np.array([1.0, 1.0, -1.0])
    x, y, z, w = Rotation.from_matrix(rotation).as_quat()
    orientation = new_message("geometry_msgs/msg/Quaternion", x=x, y=y, z=z, w=w)
    return new_message("geometry_msgs/msg/Pose", position=_point(center), orientation=orientation)


def _rotation(pose: Any) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    q = pose.orientation
    return Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()


def _xyz(message: Any) -> np.ndarray:
    return np.array([message.x, message.y, message.z], dtype=np.float64)


# --- PointCloud2 -------------------------------------------------------------------------------

# (name, offset, PointField datatype, numpy dtype): x y z rgb object_id confidence, 24 bytes.
CLOUD_FIELDS = (
    ("x", 0, 7, np.float32), ("y", 4, 7, np.float32), ("z", 8, 7, np.float32),
    ("rgb", 12, 7, np.float32), ("object_id", 16, 6, np.uint32), ("confidence", 20, 7, np.float32),
)
CLOUD_POINT_STEP = 24
_POINT_FIELD_DTYPES = {1: np.int8, 2: np.uint8, 3: np.int16, 4: np.uint16, 5: np.int32, 6: np.uint32, 7: np.float32, 8: np.float64}


@dataclass(frozen=True, eq=False)
class CloudPoints:
    """A decoded object cloud.

    points: (N, 3) float32 metres; colors: (N, 3) uint8 RGB; object_ids: (N,) uint32 track ids;
    confidence: (N,) float32 in [0, 1]; stamp_ns and frame_id from the message header.
    """

    points: np.ndarray
    colors: np.ndarray
    object_ids: np.ndarray
    confidence: np.ndarray
    stamp_ns: int
    frame_id: str

    def of_object(self, track_id: int) -> "CloudPoints":
        keep = self.object_ids == track_id
        return CloudPoints(self.points[keep], self.colors[keep], self.object_ids[keep], self.confidence[keep], self.stamp_ns, self.frame_id)


def point_cloud(objects: tuple[ObjectResult, ...], stamp: int, frame_id: str) -> Any:
    """The objects' points in one PointCloud2 (unorganised: height 1), fields as CLOUD_FIELDS."""
    dtype = np.dtype({"names": [f[0] for f in CLOUD_FIELDS], "formats": [f[3] for f in CLOUD_FIELDS],
                      "offsets": [f[1] for f in CLOUD_FIELDS], "itemsize": CLOUD_POINT_STEP})
    count = sum(len(obj.points) for obj in objects)
    records = np.zeros(count, dtype=dtype)
    start = 0
    for obj in objects:
        stop = start + len(obj.points)
        points = np.asarray(obj.points, dtype=np.float32).reshape(-1, 3)
        records["x"][start:stop], records["y"][start:stop], records["z"][start:stop] = points.T
        records["rgb"][start:stop] = _pack_rgb(obj.colors)
        records["object_id"][start:stop] = obj.track_id
        records["confidence"][start:stop] = obj.point_confidence
        start = stop
    fields = [new_message("sensor_msgs/msg/PointField", name=name, offset=offset, datatype=datatype, count=1)
              for name, offset, datatype, _ in CLOUD_FIELDS]
    xyz = np.stack([records["x"], records["y"], records["z"]], axis=1)
    return new_message(
        POINT_CLOUD2, header=header(stamp, frame_id), height=1, width=count, fields=fields,
        is_bigendian=False, point_step=CLOUD_POINT_STEP, row_step=CLOUD_POINT_STEP * count,
        data=np.frombuffer(records.tobytes(), dtype=np.uint8), is_dense=bool(np.isfinite(xyz).all()),
    )


def _pack_rgb(colors: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 -> (N,) float32 whose bits are 0x00RRGGBB (the PCL/RViz 'rgb' convention)."""
    rgb = np.asarray(colors, dtype=np.uint32).reshape(-1, 3)
    packed = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
    return packed.astype(np.uint32).view(np.float32)


def _unpack_rgb(packed: np.ndarray) -> np.ndarray:
    bits = np.ascontiguousarray(packed, dtype=np.float32).view(np.uint32)
    return np.stack([(bits >> 16) & 255, (bits >> 8) & 255, bits & 255], axis=1).astype(np.uint8)


def decode_point_cloud(message: Any) -> CloudPoints:
    """PointCloud2 with our fields -> arrays, read through its own field table, any point_step."""
    fields = {f.name: f for f in message.fields}
    missing = [name for name, *_ in CLOUD_FIELDS if name not in fields]
    if missing:
        raise ValueError(f"PointCloud2 on frame {message.header.frame_id!r} lacks field(s) {missing}")
    if message.is_bigendian:
        raise ValueError("PointCloud2: big-endian clouds are not supported")
    count = message.width * message.height
    dtype = np.dtype({"names": list(fields), "formats": [_POINT_FIELD_DTYPES[f.datatype] for f in fields.values()],
                      "offsets": [f.offset for f in fields.values()], "itemsize": message.point_step})
    records = np.frombuffer(np.asarray(message.data, dtype=np.uint8).tobytes(), dtype=dtype, count=count)
    points = np.stack([records["x"], records["y"], records["z"]], axis=1).astype(np.float32)
    return CloudPoints(points, _unpack_rgb(records["rgb"]), records["object_id"].astype(np.uint32),
                       records["confidence"].astype(np.float32), stamp_ns(message.header), message.header.frame_id)


# --- images ------------------------------------------------------------------------------------

def label_image(labels: np.ndarray, stamp: int, frame_id: str, encoding: str = "16UC1") -> Any:
    """(H, W) label image (0 background, else track id) -> sensor_msgs/Image in `encoding`."""
    if encoding not in LABEL_ENCODINGS:
        raise ValueError(f"label encoding must be one of {sorted(LABEL_ENCODINGS)}, got {encoding!r}")
    dtype = LABEL_ENCODINGS[encoding]
    if labels.size and int(labels.max()) > np.iinfo(dtype).max:
        raise ValueError(f"label image of camera {frame_id!r}: track id {int(labels.max())} does not fit {encoding}")
    return _image(np.ascontiguousarray(labels, dtype=dtype), stamp, frame_id, encoding)


def camera_image(frame: CameraFrame) -> Any:
    """A camera frame as the rgb8 Image a ROS camera driver publishes."""
    return _image(np.ascontiguousarray(frame.image, dtype=np.uint8), frame.stamp_ns, frame.camera.name, "rgb8")


def depth_image(depth: np.ndarray, stamp: int, frame_id: str) -> Any:
    """(H, W) float metres, NaN = none -> the 32FC1 Image of a registered depth stream."""
    return _image(np.ascontiguousarray(depth, dtype=np.float32), stamp, frame_id, "32FC1")


def _image(pixels: np.ndarray, stamp: int, frame_id: str, encoding: str) -> Any:
    height, width = pixels.shape[:2]
    return new_message(IMAGE, header=header(stamp, frame_id), height=height, width=width, encoding=encoding,
                       is_bigendian=0, step=pixels.strides[0], data=np.frombuffer(pixels.tobytes(), dtype=np.uint8))


def decode_label_image(message: Any) -> np.ndarray:
    """One of our label Images (16UC1 or mono8) -> (H, W) uint16 labels. Camera images are
    decoded by `ros_codecs.image_to_rgb`, which knows every encoding a robot records."""
    if message.encoding not in LABEL_ENCODINGS:
        raise ValueError(f"label image of {message.header.frame_id!r}: encoding {message.encoding!r} is not one of {sorted(LABEL_ENCODINGS)}")
    dtype = np.dtype(LABEL_ENCODINGS[message.encoding]).newbyteorder(">" if message.is_bigendian else "<")
    rows = np.asarray(message.data, dtype=np.uint8).reshape(message.height, message.step)[:, : message.width * dtype.itemsize]
    return np.ascontiguousarray(rows).view(dtype).reshape(message.height, message.width).astype(np.uint16)


def camera_info(camera: Camera, stamp: int) -> Any:
    """Intrinsics of a rig camera as CameraInfo (plumb_bob for 5 coefficients, rational_polynomial for 8)."""
    model = "rational_polynomial" if camera.dist.size == 8 else "plumb_bob"
    K = intrinsics_to_opencv(camera.K)  # CameraInfo puts pixel centres at integers
    projection = np.zeros((3, 4))
    projection[:, :3] = K
    return new_message(
        CAMERA_INFO, header=header(stamp, camera.name), height=camera.height, width=camera.width,
        distortion_model=model, d=camera.dist.astype(np.float64), k=K.reshape(-1),
        r=np.eye(3).reshape(-1), p=projection.reshape(-1),
    )


# --- our types ---------------------------------------------------------------------------------

def slot_object_array(scene: SceneObjects, label_encoding: str = "16UC1") -> Any:
    """SceneObjects -> slotlifter_msgs/SlotObjectArray (the mirror mapping is MIRROR_FIELDS)."""
    cameras = sorted(scene.labels)
    return new_message(
        SLOT_OBJECT_ARRAY, header=header(scene.stamp_ns, scene.frame_id), sequence=scene.sequence,
        objects=[_slot_object(obj, scene.stamp_ns, scene.frame_id) for obj in scene.objects],
        camera_names=cameras,
        label_masks=[label_image(scene.labels[name], scene.stamp_ns, name, label_encoding) for name in cameras],
        missing_cameras=list(scene.missing_cameras),
    )


def _slot_object(obj: ObjectResult, stamp: int, frame_id: str) -> Any:
    return new_message(
        SLOT_OBJECT, track_id=obj.track_id, slot=obj.slot, confidence=float(obj.confidence),
        centroid=_point(obj.centroid), box_center=_pose(obj.box_center, obj.box_rotation),
        box_size=_vector3(obj.box_extent), cloud=point_cloud((obj,), stamp, frame_id),
        visible_cameras=list(obj.visible_cameras),
    )


def decode_slot_object_array(message: Any) -> SceneObjects:
    """SlotObjectArray -> SceneObjects; per-object masks are rebuilt from the label images."""
    labels = {name: decode_label_image(image) for name, image in zip(message.camera_names, message.label_masks)}
    objects = tuple(_decode_slot_object(obj, labels) for obj in message.objects)
    return SceneObjects(objects=objects, background=None, labels=labels, stamp_ns=stamp_ns(message.header),
                        sequence=int(message.sequence), frame_id=message.header.frame_id,
                        missing_cameras=tuple(message.missing_cameras))


def _decode_slot_object(message: Any, labels: dict[str, np.ndarray]) -> ObjectResult:
    cloud = decode_point_cloud(message.cloud)
    return ObjectResult(
        track_id=int(message.track_id), slot=int(message.slot), points=cloud.points, colors=cloud.colors,
        point_confidence=cloud.confidence,
        masks={name: label == message.track_id for name, label in labels.items()},
        centroid=_xyz(message.centroid), box_center=_xyz(message.box_center.position),
        box_extent=_xyz(message.box_size), box_rotation=_rotation(message.box_center),
        confidence=float(message.confidence), visible_cameras=tuple(message.visible_cameras),
    )


# --- standard outputs for planners and RViz ----------------------------------------------------

def detections(scene: SceneObjects) -> Any:
    """vision_msgs/Detection3DArray: one detection per object, id = track id, metric boxes."""
    stamped = header(scene.stamp_ns, scene.frame_id)
    items = []
    for obj in scene.objects:
        hypothesis = new_message("vision_msgs/msg/ObjectHypothesis", class_id="object", score=float(obj.confidence))
        pose = new_message("geometry_msgs/msg/PoseWithCovariance", pose=_pose(obj.centroid, np.eye(3)))
        bbox = new_message("vision_msgs/msg/BoundingBox3D", center=_pose(obj.box_center, obj.box_rotation), size=_vector3(obj.box_extent))
        result = new_message("vision_msgs/msg/ObjectHypothesisWithPose", hypothesis=hypothesis, pose=pose)
        items.append(new_message("vision_msgs/msg/Detection3D", header=stamped, results=[result], bbox=bbox, id=str(obj.track_id)))
    return new_message(DETECTION3D_ARRAY, header=stamped, detections=items)


def markers(scene: SceneObjects) -> Any:
    """visualization_msgs/MarkerArray: a DELETEALL, then one translucent box per object (id = track id)."""
    stamped = header(scene.stamp_ns, scene.frame_id)
    items = [new_message("visualization_msgs/msg/Marker", header=stamped, ns="slotlifter_boxes", action=3)]
    for obj in scene.objects:
        r, g, b = track_color(obj.track_id) / 255.0
        items.append(new_message(
            "visualization_msgs/msg/Marker", header=stamped, ns="slotlifter_boxes", id=obj.track_id, type=1, action=0,
            pose=_pose(obj.box_center, obj.box_rotation), scale=_vector3(np.maximum(obj.box_extent, 1e-3)),
            color=new_message("std_msgs/msg/ColorRGBA", r=r, g=g, b=b, a=0.5),
        ))
    return new_message(MARKER_ARRAY, markers=items)


def track_color(track_id: int) -> np.ndarray:
    """(3,) uint8 colour of a track id, stable across runs (golden-angle hues)."""
    import colorsys

    hue = (track_id * 0.618033988749895) % 1.0
    return (np.array(colorsys.hsv_to_rgb(hue, 0.8, 0.95)) * 255).astype(np.uint8)


def diagnostic_array(diagnostics: "NodeDiagnostics", stamp: int, node_name: str) -> Any:
    """diagnostic_msgs/DiagnosticArray with one status: OK, WARN on drops or missing cameras, ERROR on failures."""
    level = 2 if diagnostics.failed_recently else 1 if diagnostics.dropped_recently or diagnostics.missing_cameras else 0
    values = [new_message("diagnostic_msgs/msg/KeyValue", key=key, value=value) for key, value in diagnostics.as_key_values()]
    status = new_message(
        "diagnostic_msgs/msg/DiagnosticStatus", level=level, name=f"{node_name}: perception",
        message=diagnostics.summary(), hardware_id=node_name, values=values,
    )
    return new_message(DIAGNOSTIC_ARRAY, header=header(stamp, ""), status=[status])
