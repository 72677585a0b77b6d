"""What a rig produces and what the perception pipeline returns: the node's two contracts.

Cameras (live, bag replay, simulator) produce `FrameSet`s; `perception` turns one into
`SceneObjects`; transports only encode and decode these. Everything here is metric and in the
world/rig frame named by `frame_id`; images are numpy arrays as a camera delivers them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from slotlifter_node.geometry.camera import Camera


@dataclass(frozen=True, eq=False)
class CameraFrame:
    """One image from one calibrated camera.

    image: (H, W, 3) uint8 RGB, H x W equal to the camera's calibrated size or resized on use.
    camera: calibration of the camera that took it (pose in the world frame `FrameSet.frame_id`).
    stamp_ns: capture time, nanoseconds since the epoch (ROS time).
    depth: optional (H, W) float32 metric z-depth (RGB-D cameras, the simulator); NaN = none.
    """

    image: np.ndarray
    camera: Camera
    stamp_ns: int
    depth: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class FrameSet:
    """Synchronised frames of all cameras of a rig.

    frames: camera name -> frame; cameras that delivered nothing are absent.
    expected_cameras: every camera the rig file names, so that a missing one can be reported.
    stamp_ns: the frame set's stamp (the trigger stamp, or the mean of the frames' stamps).
    sequence: monotonically increasing frame-set id.
    frame_id: name of the world/rig frame the camera poses are in.
    """

    frames: dict[str, CameraFrame]
    expected_cameras: tuple[str, ...]
    stamp_ns: int
    sequence: int
    frame_id: str = "world"

    @property
    def missing_cameras(self) -> tuple[str, ...]:
        return tuple(name for name in self.expected_cameras if name not in self.frames)


@dataclass(frozen=True, eq=False)
class ObjectResult:
    """One object (or the background) found in a frame set.

    track_id: id kept across frame sets (0 is reserved for the background).
    slot: index of the model slot it came from (changes between frame sets; track_id does not;
        two objects share one where measured depth shows that slot's surfaces apart).
    points: (N, 3) float32 metres in `SceneObjects.frame_id`.
    colors: (N, 3) uint8 RGB per point.
    point_confidence: (N,) float32 in [0, 1].
    masks: camera name -> (H, W) bool at that camera's native resolution.
    centroid: (3,) metres.
    box_center, box_extent: (3,) metres; box_rotation: (3, 3) oriented bounding box axes.
    confidence: in [0, 1].
    visible_cameras: names of the cameras in which the mask is non-empty.
    """

    track_id: int
    slot: int
    points: np.ndarray
    colors: np.ndarray
    point_confidence: np.ndarray
    masks: dict[str, np.ndarray]
    centroid: np.ndarray
    box_center: np.ndarray
    box_extent: np.ndarray
    box_rotation: np.ndarray
    confidence: float
    visible_cameras: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class SceneObjects:
    """The perception result of one frame set.

    objects: the object slots that passed the thresholds (background excluded).
    background: the table/background slot, or None if none was confirmed.
    labels: camera name -> (H, W) uint16 label image at native resolution; 0 = background,
        otherwise the object's track_id.
    stamp_ns, sequence, frame_id: copied from the input frame set.
    missing_cameras: cameras of the rig that were not in the frame set.
    timings: stage name -> seconds (encode, render, postprocess).
    """

    objects: tuple[ObjectResult, ...]
    background: ObjectResult | None
    labels: dict[str, np.ndarray]
    stamp_ns: int
    sequence: int
    frame_id: str
    missing_cameras: tuple[str, ...] = ()
    timings: dict[str, float] = field(default_factory=dict)
