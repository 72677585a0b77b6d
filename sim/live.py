"""A live simulated rig: synchronised multi-camera frame sets at a set rate, a scene that changes.

Iterating a `LiveSimRig` yields `FrameSet`s, exactly what a real rig's driver delivers (images,
calibration, stamps, optional depth). Between frame sets a script changes the scene, as a robot
would: an object is picked (removed), one is moved, one is added. The ground truth (object ids,
meshes, poses, instance images, the change made) is kept apart, in `truth(sequence)`, because a
real rig has none. Object ids persist over the stream; an added object gets a fresh id.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass, replace
from itertools import count
from typing import Iterator

import numpy as np

from slotlifter_node.data.format import ObjectRecord
from slotlifter_node.frames import CameraFrame, FrameSet
from slotlifter_node.geometry.rig import Rig
from slotlifter_sim.config import SceneConfig
from slotlifter_sim.renderer import SceneRenderer
from slotlifter_sim.scenes import Scene, make_scene, move_object, place_new_object

CHANGES = ("pick", "move", "add")
MAX_OBJECT_ID = 255  # instance images are 8-bit


@dataclass(frozen=True)
class LiveRigConfig:
    """How the live rig runs."""

    rate_hz: float = 2.0  # frame sets per second
    stamp_jitter_s: float = 0.003  # each camera's stamp is off the trigger by up to +-this
    width: int | None = None  # render size; None = the rig's native size (height keeps the aspect)
    with_depth: bool = True  # deliver depth like an RGB-D camera
    script: tuple[str, ...] = CHANGES  # scene changes, applied in turn and cycled
    frame_sets_per_change: int = 1  # unchanged frame sets between two changes
    realtime: bool = True  # sleep to keep the rate; False runs as fast as it renders (tests)
    seed: int = 0
    scene: SceneConfig = SceneConfig()

    def __post_init__(self) -> None:
        unknown = [change for change in self.script if change not in CHANGES]
        if unknown:
            raise ValueError(f"LiveRigConfig.script: unknown changes {unknown}, expected some of {CHANGES}")
        if self.rate_hz <= 0 or self.frame_sets_per_change < 1:
            raise ValueError(f"LiveRigConfig: need rate_hz > 0 and frame_sets_per_change >= 1, got {self.rate_hz}, {self.frame_sets_per_change}")


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """What the simulator knows about one frame set.

    objects: the objects on the table (ids as in `instance`).
    instance: camera name -> (H, W) uint8 instance ids (0 = table/background).
    change: the scripted change made just before this frame set ("pick", "move", "add"), or None.
    changed_object: id of the object picked, moved or added, or None.
    """

    sequence: int
    stamp_ns: int
    objects: tuple[ObjectRecord, ...]
    instance: dict[str, np.ndarray]
    change: str | None
    changed_object: int | None


class LiveSimRig:
    """Iterate for an endless stream of `FrameSet`s; look ground truth up with `truth`."""

    def __init__(self, rig: Rig, config: LiveRigConfig = LiveRigConfig(), keep_truth: int = 256) -> None:
        self.rig = rig if config.width is None else rig.resized(config.width, rig.height_for_width(config.width))
        self.config = config
        self.rng = np.random.default_rng([config.seed, 2])
        self.scene: Scene = make_scene(config.seed, config.scene)
        self.next_id = max((obj.object_id for obj in self.scene.objects), default=0) + 1
        self.keep_truth = keep_truth
        self._truth: OrderedDict[int, GroundTruth] = OrderedDict()

    def truth(self, sequence: int) -> GroundTruth:
        """Ground truth of a recent frame set (the last `keep_truth` are kept)."""
        if sequence not in self._truth:
            raise KeyError(f"no ground truth kept for frame set {sequence}")
        return self._truth[sequence]

    def __iter__(self) -> Iterator[FrameSet]:
        period_ns = int(round(1e9 / self.config.rate_hz))
        start_ns = time.time_ns()
        renderer = SceneRenderer(self.scene)
        change, changed = None, None
        for sequence in count():
            if sequence and sequence % self.config.frame_sets_per_change == 0:
                scripted = self.config.script[(sequence // self.config.frame_sets_per_change - 1) % len(self.config.script)]
                change, changed = self._apply(scripted)
                renderer = SceneRenderer(self.scene)
            stamp_ns = start_ns + sequence * period_ns
            if self.config.realtime:
                time.sleep(max(0.0, (stamp_ns - time.time_ns()) / 1e9))
            yield self._frame_set(renderer, sequence, stamp_ns, change, changed)
            change, changed = None, None

    def _frame_set(self, renderer: SceneRenderer, sequence: int, stamp_ns: int, change: str | None, changed: int | None) -> FrameSet:
        frames, instance = {}, {}
        jitter_ns = self.config.stamp_jitter_s * 1e9
        for camera in self.rig.cameras:
            view = renderer.render(camera)
            camera_stamp = stamp_ns + int(round(self.rng.uniform(-jitter_ns, jitter_ns)))
            frames[camera.name] = CameraFrame(view.rgb, camera, camera_stamp, view.depth if self.config.with_depth else None)
            instance[camera.name] = view.instance
        objects = tuple(obj.to_record() for obj in self.scene.objects)
        self._truth[sequence] = GroundTruth(sequence, stamp_ns, objects, instance, change, changed)
        while len(self._truth) > self.keep_truth:
            self._truth.popitem(last=False)
        return FrameSet(frames, self.rig.camera_names, stamp_ns, sequence, self.rig.frame_id)

    def _apply(self, change: str) -> tuple[str | None, int | None]:
        """Make one scripted change; returns (change, object id), or (None, None) if impossible."""
        objects = list(self.scene.objects)
        if change in ("pick", "move") and not objects:
            return None, None
        if change == "pick":
            picked = objects.pop(int(self.rng.integers(len(objects))))
            self._set_objects(objects)
            return change, picked.object_id
        if change == "move":
            index = int(self.rng.integers(len(objects)))
            others = objects[:index] + objects[index + 1 :]
            moved = move_object(self.rng, self.config.scene, objects[index], others)
            if moved is None:
                return None, None
            objects[index] = moved
            self._set_objects(objects)
            return change, moved.object_id
        if self.next_id > MAX_OBJECT_ID:
            return None, None
        added = place_new_object(self.rng, self.config.scene, self.next_id, objects)
        if added is None:
            return None, None
        self.next_id += 1
        self._set_objects(objects + [added])
        return change, added.object_id

    def _set_objects(self, objects: list) -> None:
        self.scene = replace(self.scene, objects=tuple(objects))
