"""The node's parameters: one frozen dataclass, the only place any default lives.

ROS 2 parameter declarations (transport/ros2.py), `launch/params/*.yaml` and the ROS-free
launcher all derive from `NodeParams`; `launch/params/slotlifter.yaml` is its rendering by
`to_ros_yaml()` and a test keeps it so. A bad or unknown parameter stops start-up with a
`ParamsError` that names it (and the file it came from).

Topic names are relative, so that a namespace or a launch-file remap moves them; `{camera}` in
a topic template is replaced by each camera's name from the rig file.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml

RELIABILITIES = ("reliable", "best_effort")
DURABILITIES = ("volatile", "transient_local")


class ParamsError(ValueError):
    """A parameter is unknown, of the wrong type or out of range."""


def param(default: Any, doc: str, *, low: float | None = None, high: float | None = None,
          choices: tuple[str, ...] | None = None) -> Any:
    """A dataclass field with its one-line doc and its allowed range or choices."""
    return dataclasses.field(default=default, metadata={"doc": doc, "low": low, "high": high, "choices": choices})


@dataclass(frozen=True)
class NodeParams:
    # cameras and model
    rig_file: str = param("calibration/rigs/sim-tabletop-4cam.yaml", "rig YAML: camera names, poses, intrinsics, workspace")
    camera_names: tuple[str, ...] = param((), "cameras to use, by rig-file name; empty = every camera of the rig")
    checkpoint: str = param("models/slotlifter-tabletop.pt", "trained model checkpoint (.pt)")
    device: str = param("cpu", "torch device for inference", choices=("cpu", "cuda"))
    render_size: int = param(0, "square resolution masks and depth are rendered at; 0 = the pipeline's default", low=0, high=1024)
    inference_threads: int = param(0, "torch CPU threads for inference; 0 = torch's default (all cores)", low=0, high=256)
    precision: str = param("auto", "network float type; auto = bfloat16 where the device has it natively, else float32",
                           choices=("auto", "float32", "bfloat16"))
    use_measured_depth: bool = param(True, "where a camera sends depth: clouds from it, and its table pixels are background")
    fine_points: int = param(8, "samples per ray of the second render pass, near the coarse surfaces; 0 = whole rays, as one pass", low=0, high=256)
    depth_segments: bool = param(True, "where every camera sends depth: objects are its connected surfaces above the table, divided among the slots")
    refine_masks: bool = param(False, "snap each camera's slot masks to its image's colour edges (helps where masks come from the slots, not depth)")
    surface_masks: bool = param(False, "where a camera sends depth: read its slot masks on a short segment around the measured surface, not along whole rays")
    # topics (relative names; `{camera}` = camera name)
    image_topic: str = param("{camera}/image_raw", "input image topic template (sensor_msgs/Image)")
    camera_info_topic: str = param("{camera}/camera_info", "input CameraInfo topic template; overrides the rig's intrinsics")
    depth_topic: str = param("", "input depth topic template (sensor_msgs/Image 16UC1 mm or 32FC1 m, registered to the colour image); empty = none")
    objects_topic: str = param("slotlifter/objects", "slotlifter_msgs/SlotObjectArray output")
    cloud_topic: str = param("slotlifter/cloud", "sensor_msgs/PointCloud2 of all objects")
    labels_topic: str = param("slotlifter/labels/{camera}", "per-camera label image (0 = background, else track id)")
    detections_topic: str = param("slotlifter/detections", "vision_msgs/Detection3DArray output")
    markers_topic: str = param("slotlifter/markers", "visualization_msgs/MarkerArray boxes for RViz")
    diagnostics_topic: str = param("/diagnostics", "diagnostic_msgs/DiagnosticArray (absolute, as diagnostic_aggregator expects)")
    frame_id: str = param("", "world frame of the outputs; empty = the rig file's frame_id")
    label_encoding: str = param("16UC1", "label image encoding (mono8 holds track ids up to 255)", choices=("16UC1", "mono8"))
    # synchronisation and back-pressure
    sync_slop_s: float = param(0.02, "largest stamp spread within one frame set, seconds", low=0.0, high=1.0)
    sync_queue_size: int = param(10, "images kept per camera while waiting for a match", low=1, high=1000)
    camera_timeout_s: float = param(1.0, "a camera silent this long (by stamps; > one frame period) is reported missing, not waited for", low=0.01, high=60.0)
    min_cameras: int = param(2, "fewest cameras a frame set may have", low=1, high=64)
    inference_queue_length: int = param(2, "frame sets waiting for inference; when full the OLDEST is dropped", low=1, high=100)
    # QoS: sensor-data profile for images (best effort, shallow), reliable for results
    image_qos_reliability: str = param("best_effort", "image/camera_info subscription reliability", choices=RELIABILITIES)
    image_qos_depth: int = param(5, "image subscription history depth (keep last)", low=1, high=1000)
    image_qos_durability: str = param("volatile", "image subscription durability", choices=DURABILITIES)
    output_qos_reliability: str = param("reliable", "output publisher reliability", choices=RELIABILITIES)
    output_qos_depth: int = param(10, "output publisher history depth (keep last)", low=1, high=1000)
    output_qos_durability: str = param("volatile", "output publisher durability", choices=DURABILITIES)
    # rates
    diagnostics_period_s: float = param(1.0, "seconds between diagnostics messages", low=0.05, high=60.0)
    rate_window_s: float = param(5.0, "window over which input/output rates and latencies are measured", low=0.5, high=600.0)

    def __post_init__(self) -> None:
        for spec in dataclasses.fields(self):
            _check(spec, getattr(self, spec.name))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], source: str = "parameters") -> "NodeParams":
        """NodeParams from name -> value (YAML lists become tuples); unknown names are refused."""
        known = {spec.name: spec for spec in dataclasses.fields(cls)}
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise ParamsError(f"{source}: unknown parameter(s) {unknown}; known: {sorted(known)}")
        converted = {name: _convert(known[name], value) for name, value in values.items()}
        try:
            return cls(**converted)
        except ParamsError as error:
            raise ParamsError(f"{source}: {error}") from None

    @classmethod
    def from_yaml(cls, path: str | Path, node_name: str = "slotlifter_node") -> "NodeParams":
        """Read a ROS 2 params file: `/**:` (or `<node_name>:`) -> `ros__parameters:` -> values."""
        path = Path(path)
        try:
            document = yaml.safe_load(path.read_text()) or {}
        except (OSError, yaml.YAMLError) as error:
            raise ParamsError(f"{path}: cannot read params file: {error}") from None
        return cls.from_mapping(_ros_parameters(document, path, node_name), str(path))

    def to_ros_yaml(self) -> str:
        """These parameters as a ROS 2 params file, each with its doc and range as a comment."""
        lines = ["# Generated from slotlifter_node.node.params.NodeParams (NodeParams().to_ros_yaml()).",
                 "/**:", "  ros__parameters:"]
        for spec in dataclasses.fields(self):
            value = getattr(self, spec.name)
            rendered = yaml.safe_dump(list(value) if isinstance(value, tuple) else value, default_flow_style=True).strip()
            rendered = rendered.removesuffix("\n...").removesuffix("...").strip()
            # rcl's params-file parser cannot type an empty list, so an empty one stays a comment.
            prefix = "# " if value == () else ""
            lines.append(f"    {prefix}{spec.name}: {rendered}  # {_describe(spec)}")
        return "\n".join(lines) + "\n"


def _ros_parameters(document: Any, path: Path, node_name: str) -> dict:
    if not isinstance(document, dict):
        raise ParamsError(f"{path}: expected a mapping at the top level")
    sections = [document[key] for key in ("/**", node_name, f"/{node_name}") if key in document]
    if not sections:
        raise ParamsError(f"{path}: no '/**:' or '{node_name}:' section")
    values: dict = {}
    for section in sections:
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
            raise ParamsError(f"{path}: a node section needs a 'ros__parameters:' mapping")
        values.update(section["ros__parameters"])
    return values


def _convert(spec: dataclasses.Field, value: Any) -> Any:
    if spec.type == "tuple[str, ...]" and isinstance(value, list):
        return tuple(value)
    if spec.type == "float" and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


_TYPES = {"str": str, "int": int, "float": float, "bool": bool}


def _check(spec: dataclasses.Field, value: Any) -> None:
    name, meta = spec.name, spec.metadata
    if spec.type == "tuple[str, ...]":
        if not isinstance(value, tuple) or not all(isinstance(item, str) for item in value):
            raise ParamsError(f"parameter {name!r}: expected a list of strings, got {value!r}")
        return
    expected = _TYPES[spec.type]
    if not isinstance(value, expected) or (expected is not bool and isinstance(value, bool)):
        raise ParamsError(f"parameter {name!r}: expected {spec.type}, got {type(value).__name__} {value!r}")
    if meta["choices"] is not None and value not in meta["choices"]:
        raise ParamsError(f"parameter {name!r}: {value!r} is not one of {list(meta['choices'])}")
    if meta["low"] is not None and not meta["low"] <= value <= meta["high"]:
        raise ParamsError(f"parameter {name!r}: {value!r} is outside [{meta['low']}, {meta['high']}]")


def _describe(spec: dataclasses.Field) -> str:
    meta = spec.metadata
    allowed = f" [{meta['low']}, {meta['high']}]" if meta["low"] is not None else ""
    allowed += f"; one of {list(meta['choices'])}" if meta["choices"] else ""
    return meta["doc"] + allowed
