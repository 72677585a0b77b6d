"""Reader for the public uORF-format data sets (CLEVR-567, Room-Chair, Room-Diverse, ...), so a
user who has them can reproduce the paper's numbers with `--data DIR`.

The format, as those data sets are distributed:
- one folder per split, named `train` / `test` (or `<name>_train` / `<name>_test`); a `val`
  folder is optional (without one, the last 5 % of the training scenes are the val split);
- in a split folder, per view of per scene, three files sharing a stem that contains the scene
  number as `sc<NNNN>`, e.g. `00012_sc0003_az02`:
    `<stem>.png`       the RGB image (square; 256 x 256 in the originals);
    `<stem>_RT.txt`    the 4 x 4 camera-to-world matrix as text, Blender / OpenGL camera axes
                       (x right, y up, looking along -z), in the renderer's units;
    `<stem>_mask.png`  the instance segmentation (test scenes): one grey level per object, the
                       background being the level that covers most of the image border;
- fixed intrinsics for every image: focal lengths (350/320 * W, 350/240 * H) pixels, principal
  point at the image centre;
- scene units: positions divided by 7 give the model's units (uORF's `nss_scale`), so the
  SceneBox here is centred at the origin with half extent 7.

The views of a scene are taken in file-name order; the first `num_source_views` are its source
views, the rest novel ones. Depth does not exist in this format (NaN). Instance ids are ranks of
the mask's grey levels within one view (1..n), so they are comparable within a view only,
which is all the per-image metrics need.
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from slotlifter_node.data.format import DatasetFormatError, SceneMeta, ViewImages
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.conventions import opengl_to_opencv_pose
from slotlifter_node.geometry.scene_box import SceneBox

UORF_SCENE_SCALE = 7.0
UORF_FOCAL_RATIO = (350.0 / 320.0, 350.0 / 240.0)
VAL_FRACTION = 0.05
_SCENE_NUMBER = re.compile(r"sc(\d+)")


def uorf_intrinsics(width: int, height: int) -> np.ndarray:
    """(3, 3) K of a uORF image of the given size."""
    return np.array(
        [[UORF_FOCAL_RATIO[0] * width, 0.0, width / 2], [0.0, UORF_FOCAL_RATIO[1] * height, height / 2], [0.0, 0.0, 1.0]]
    )


def read_uorf_pose(path: Path) -> np.ndarray:
    """(4, 4) OpenCV cam_to_world from a `*_RT.txt` (OpenGL axes), still in the file's units."""
    try:
        pose = np.loadtxt(path, dtype=np.float64)
    except ValueError as error:
        raise DatasetFormatError(f"{path}: not a 4x4 matrix of numbers ({error})") from None
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise DatasetFormatError(f"{path}: expected a finite 4x4 matrix, got shape {pose.shape}")
    return opengl_to_opencv_pose(pose)


def mask_to_instance(mask: np.ndarray) -> np.ndarray:
    """(H, W), (H, W, 3) BGR or (H, W, 4) BGRA mask image -> (H, W) uint8 ids: 0 for the background (the grey level
    most common on the border), 1..n for the other grey levels in increasing order."""
    grey = cv2.cvtColor(mask[..., :3], cv2.COLOR_BGR2GRAY) if mask.ndim == 3 else mask
    border = np.concatenate([grey[0], grey[-1], grey[:, 0], grey[:, -1]])
    levels, counts = np.unique(border, return_counts=True)
    background = levels[np.argmax(counts)]
    objects = np.unique(grey[grey != background])
    instance = np.zeros(grey.shape, np.uint8)
    foreground = grey != background
    instance[foreground] = (np.searchsorted(objects, grey[foreground]) + 1).astype(np.uint8)
    return instance


class UorfScenes:
    """The scenes of one split of a uORF-format data set (a `SceneSource`)."""

    def __init__(self, root: str | Path, split: str, *, num_source_views: int = 1) -> None:
        self.root = Path(root)
        self.num_source_views = num_source_views
        self.scenes = _split_scenes(self.root, split)
        if not self.scenes:
            raise DatasetFormatError(f"{self.root}: uORF split {split!r} has no scenes")

    def __len__(self) -> int:
        return len(self.scenes)

    def meta(self, index: int) -> SceneMeta:
        scene_id, stems = self.scenes[index]
        cameras = tuple(_camera(index, stem) for index, stem in enumerate(stems))
        if len(cameras) < self.num_source_views:
            raise DatasetFormatError(f"{stems[0].parent}: scene {scene_id} has {len(cameras)} views, fewer than {self.num_source_views} source views")
        roles = ("source",) * self.num_source_views + ("novel",) * (len(cameras) - self.num_source_views)
        return SceneMeta(scene_id, int(scene_id), cameras, roles, (), SceneBox((0.0, 0.0, 0.0), UORF_SCENE_SCALE))

    def view(self, index: int, camera: Camera) -> ViewImages:
        stem = self.scenes[index][1][int(camera.name)]
        rgb = _imread(stem.with_name(stem.name + ".png"), cv2.IMREAD_COLOR)
        mask_path = stem.with_name(stem.name + "_mask.png")
        # training scenes come without masks: their ids are unknown, shown as all background
        instance = mask_to_instance(_imread(mask_path, cv2.IMREAD_UNCHANGED)) if mask_path.is_file() else np.zeros(rgb.shape[:2], np.uint8)
        if instance.shape != rgb.shape[:2]:
            raise DatasetFormatError(f"{mask_path}: size {instance.shape[::-1]} differs from its image's {rgb.shape[1::-1]}")
        depth = np.full(rgb.shape[:2], np.nan, np.float32)
        return ViewImages(rgb=cv2.cvtColor(rgb, cv2.COLOR_BGR2RGB), depth=depth, instance=instance)


def _camera(index: int, stem: Path) -> Camera:
    """The camera of a view; its name is the view's index within the scene."""
    image_path = stem.with_name(stem.name + ".png")
    try:
        with Image.open(image_path) as image:  # reads the header only
            width, height = image.size
    except OSError as error:
        raise DatasetFormatError(f"{image_path}: missing or not a readable image ({error})") from None
    return Camera(str(index), width, height, uorf_intrinsics(width, height), read_uorf_pose(stem.with_name(stem.name + "_RT.txt")))


def _split_scenes(root: Path, split: str) -> list[tuple[str, list[Path]]]:
    """[(scene id, view stems in file-name order)] of a split."""
    if split == "val" and _split_folder(root, "val") is None:
        train = _scenes_in(_require_split_folder(root, "train"))
        return train[len(train) - _val_count(len(train)) :]
    scenes = _scenes_in(_require_split_folder(root, split))
    if split == "train" and _split_folder(root, "val") is None:
        return scenes[: len(scenes) - _val_count(len(scenes))]
    return scenes


def _val_count(num_train: int) -> int:
    return max(1, round(num_train * VAL_FRACTION)) if num_train > 1 else 0


def _split_folder(root: Path, split: str) -> Path | None:
    for candidate in [root / split, *sorted(root.glob(f"*_{split}"))]:
        if candidate.is_dir():
            return candidate
    return None


def _require_split_folder(root: Path, split: str) -> Path:
    folder = _split_folder(root, split)
    if folder is None:
        raise DatasetFormatError(f"{root}: no dataset.yaml (our format) and no uORF split folder '{split}' or '*_{split}'")
    return folder


def _scenes_in(folder: Path) -> list[tuple[str, list[Path]]]:
    scenes: dict[str, list[Path]] = {}
    for pose_file in sorted(folder.glob("*_RT.txt")):
        stem = pose_file.with_name(pose_file.name[: -len("_RT.txt")])
        match = _SCENE_NUMBER.search(stem.name)
        if match is None:
            raise DatasetFormatError(f"{pose_file}: no scene number 'sc<NNNN>' in the file name")
        scenes.setdefault(match.group(1), []).append(stem)
    return sorted(scenes.items())


def _imread(path: Path, flags: int) -> np.ndarray:
    image = cv2.imread(str(path), flags)
    if image is None:
        raise DatasetFormatError(f"{path}: missing or not a readable image")
    return image
