"""Board images for calibration, from a folder or from a bag.

Folder layout (one sub-folder per camera, one file per capture):

    DIR/
      <camera name>/            e.g. cam0/, front/ - the names the rig file will use
        <view id>.png           .png, .jpg, .jpeg or .bmp; files with the same view id in
                                different camera folders were taken at the same moment (the
                                board did not move between them): that is what ties cameras
                                together, so name them by capture (000.png, 001.png, ...)

Bag (ROS 1 .bag, ROS 2 folder, .mcap or .db3): sensor_msgs/Image or CompressedImage topics, one
per camera. Messages of different cameras whose header stamps lie within `slop_s` of each other
form one view; views closer than `min_interval_s` to the previous one are skipped, since
consecutive frames of a slowly moved board add nothing but time.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from slotlifter_calibration.calibrate import LabelledImage

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")


class InputError(ValueError):
    """An image folder or bag that does not hold calibration images; names the path."""


@dataclass(frozen=True)
class FolderImages:
    """The images of a calibration folder (see the module docstring); iterate for LabelledImages."""

    root: Path
    files: tuple[tuple[str, str, Path], ...]  # (camera, view, file)

    def __iter__(self) -> Iterator[LabelledImage]:
        for camera, view, path in self.files:
            image = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if image is None:
                raise InputError(f"{path}: not a readable image")
            yield LabelledImage(camera, view, cv2.cvtColor(image, cv2.COLOR_BGR2RGB))

    def __len__(self) -> int:
        return len(self.files)


def folder_images(root: str | Path) -> FolderImages:
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"{root}: image folder not found")
    camera_dirs = sorted(path for path in root.iterdir() if path.is_dir())
    if not camera_dirs:
        raise InputError(f"{root}: expected one sub-folder of images per camera (e.g. {root}/cam0/000.png), found none")
    files = tuple((camera_dir.name, path.stem, path) for camera_dir in camera_dirs
                  for path in sorted(camera_dir.iterdir()) if path.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise InputError(f"{root}: the camera folders {[d.name for d in camera_dirs]} hold no {'/'.join(IMAGE_SUFFIXES)} images")
    return FolderImages(root, files)


def camera_name_for_topic(topic: str) -> str:
    """/front/color/image_raw -> front_color: the topic without its image suffix, '/' -> '_'."""
    parts = [part for part in topic.split("/") if part]
    while len(parts) > 1 and parts[-1] in ("image_raw", "image_rect", "image_color", "image", "compressed"):
        parts.pop()
    return "_".join(parts)


def bag_images(path: str | Path, topics: dict[str, str] | None = None, slop_s: float = 0.01,
               min_interval_s: float = 0.5) -> Iterator[LabelledImage]:
    """Views from a bag. topics: camera name -> image topic; None = every image topic."""
    from rosbags.typesys import Stores, get_typestore

    from slotlifter_node.transport.bag import BagReader

    with BagReader(path, get_typestore(Stores.ROS2_JAZZY)) as reader:
        image_topics = {topic: kind for topic, kind in reader.topic_types().items() if kind in IMAGE_TYPES}
        if topics is None:
            topics = {camera_name_for_topic(topic): topic for topic in sorted(image_topics)}
        if not topics:
            raise InputError(f"{path}: no sensor_msgs/Image or CompressedImage topics in the bag")
        for camera, topic in topics.items():
            if topic not in image_topics:
                raise InputError(f"{path}: camera {camera!r}: topic {topic} is not an image topic of the bag; "
                                 f"image topics: {sorted(image_topics)}")
        camera_of = {topic: camera for camera, topic in topics.items()}
        grouper = _ViewGrouper(int(slop_s * 1e9), int(min_interval_s * 1e9))
        for view, group in _views(reader.messages(list(camera_of)), camera_of, grouper):
            for camera, message in group.items():
                yield LabelledImage(camera, view, _decode(message, f"{path}: {topics[camera]}"))


def _views(messages, camera_of: dict[str, str], grouper: "_ViewGrouper"):
    from slotlifter_node.ros_codecs import stamp_to_ns

    for item in messages:
        yield from grouper.add(camera_of[item.topic], stamp_to_ns(item.message.header.stamp), item.message)
    yield from grouper.flush()


def _decode(message, where: str) -> np.ndarray:
    from slotlifter_node.ros_codecs import compressed_to_rgb, image_to_rgb

    return compressed_to_rgb(message, where) if hasattr(message, "format") else image_to_rgb(message, where)


class _ViewGrouper:
    """Groups time-ordered (camera, stamp, message) into views: one message per camera, stamps
    within slop of the group's first; a group is emitted when a message no longer fits it."""

    def __init__(self, slop_ns: int, min_interval_ns: int) -> None:
        self.slop_ns, self.min_interval_ns = slop_ns, min_interval_ns
        self._group: dict[str, object] = {}
        self._group_stamp = 0
        self._last_emitted: int | None = None

    def add(self, camera: str, stamp_ns: int, message) -> list[tuple[str, dict[str, object]]]:
        emitted = []
        if self._group and (camera in self._group or abs(stamp_ns - self._group_stamp) > self.slop_ns):
            emitted = self.flush()
        if not self._group:
            self._group_stamp = stamp_ns
        self._group[camera] = message
        return emitted

    def flush(self) -> list[tuple[str, dict[str, object]]]:
        group, stamp = self._group, self._group_stamp
        self._group = {}
        if not group or (self._last_emitted is not None and stamp - self._last_emitted < self.min_interval_ns):
            return []
        self._last_emitted = stamp
        return [(f"{stamp:019d}", group)]
