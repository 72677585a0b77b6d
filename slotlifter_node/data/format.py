"""The on-disk scene format shared by the simulator (writer) and training (reader).

Layout of a data set directory DIR::

    DIR/dataset.yaml                      the index: format_version, generator settings, splits
    DIR/scenes/<scene_id>/scene.yaml      cameras, objects, scene box (written LAST: its presence
                                          marks the scene as finished, which resumption relies on)
    DIR/scenes/<scene_id>/<camera>.rgb.png       8-bit RGB
    DIR/scenes/<scene_id>/<camera>.depth.png     16-bit z-depth in millimetres, 0 = no surface
    DIR/scenes/<scene_id>/<camera>.instance.png  8-bit instance ids, 0 = table and background
    DIR/scenes/<scene_id>/objects.npz            ground-truth meshes in each object's own frame

`dataset.yaml`::

    format_version: 1
    complete: true                                    # false while the generator is still writing
    image_size: [W, H]
    scene_box: {center: [x, y, z], half_extent: h}    # world metres -> model units (SceneBox)
    generator: {...}                                  # free-form settings: rig, seed, flags
    splits: {train: [scene ids], val: [...], test: [...]}

`scene.yaml`::

    format_version: 1
    scene_id: "000042"
    scene_seed: 42                 # rebuilds the same scene in the simulator (re-rendering)
    frame_id: world
    scene_box: {center: [x, y, z], half_extent: h}
    cameras:                       # in this order; every name has the three PNGs above
      - {name, role: source | novel, width, height, K: 3x3, dist: [OpenCV coeffs], cam_to_world: 4x4}
    objects:                       # id = value in the instance images (1..n)
      - {id, shape, params: {name: metres}, color: [r, g, b] in [0, 1], pose: 4x4 object_to_world}

Conventions: OpenCV cameras (`geometry.camera`), world metres, z up, table top at z = 0.
In memory depth is float32 metres with NaN where no surface was hit (as in `frames.CameraFrame`).
`objects.npz` holds `<id>.vertices` (N, 3) float32 in the object frame and `<id>.faces` (M, 3)
int32 per object; world vertices = pose applied to them. Every file is written byte-for-byte
deterministically (fixed zip timestamps), so the same generator seed gives the same bytes.
"""

from __future__ import annotations

import io
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.scene_box import SceneBox

FORMAT_VERSION = 1
ROLES = ("source", "novel")
SPLITS = ("train", "val", "test")
DEPTH_UNITS_PER_METRE = 1000.0
SCENE_FILE = "scene.yaml"
INDEX_FILE = "dataset.yaml"

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Dumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):
    """Quotes digit-only strings: YAML 1.2 readers would otherwise take scene id 000008 for 8."""


_Dumper.add_representer(str, lambda dumper, text: dumper.represent_scalar("tag:yaml.org,2002:str", text, style="'" if text.isdigit() else None))


class DatasetFormatError(ValueError):
    """A data set file is missing, of another format version or ill-formed (names file and field)."""


@dataclass(frozen=True, eq=False)
class ObjectRecord:
    """One ground-truth object.

    object_id: its value in the instance images (1..n).
    shape: primitive name (box, cylinder, sphere, capsule, cone, torus, mug, l_shape).
    params: shape size parameters, metres (e.g. {"radius": 0.03, "height": 0.1}).
    color: (3,) float RGB in [0, 1].
    pose: (4, 4) object_to_world.
    vertices: (N, 3) float32 in the object frame; faces: (M, 3) int32.
    """

    object_id: int
    shape: str
    params: dict[str, float]
    color: tuple[float, float, float]
    pose: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray

    def world_vertices(self) -> np.ndarray:
        """(N, 3) float64 vertices in the world frame."""
        return self.vertices.astype(np.float64) @ self.pose[:3, :3].T + self.pose[:3, 3]


@dataclass(frozen=True, eq=False)
class ViewImages:
    """What one camera saw: rgb (H, W, 3) uint8, depth (H, W) float32 metres (NaN = nothing hit),
    instance (H, W) uint8 (0 = table/background)."""

    rgb: np.ndarray
    depth: np.ndarray
    instance: np.ndarray


@dataclass(frozen=True, eq=False)
class SceneMeta:
    """Everything of a scene but its images (cheap to read)."""

    scene_id: str
    scene_seed: int
    cameras: tuple[Camera, ...]
    roles: tuple[str, ...]
    objects: tuple[ObjectRecord, ...]
    scene_box: SceneBox
    frame_id: str = "world"

    def __post_init__(self) -> None:
        if len(self.roles) != len(self.cameras):
            raise ValueError(f"scene {self.scene_id}: {len(self.cameras)} cameras but {len(self.roles)} roles")
        bad = [role for role in self.roles if role not in ROLES]
        if bad:
            raise ValueError(f"scene {self.scene_id}: unknown camera roles {bad}, expected one of {ROLES}")

    def cameras_with_role(self, role: str) -> tuple[Camera, ...]:
        return tuple(camera for camera, r in zip(self.cameras, self.roles) if r == role)

    @property
    def source_cameras(self) -> tuple[Camera, ...]:
        return self.cameras_with_role("source")

    @property
    def novel_cameras(self) -> tuple[Camera, ...]:
        return self.cameras_with_role("novel")


@dataclass(frozen=True, eq=False)
class SceneRecord:
    """A whole scene: its metadata plus the images of every camera (camera name -> images)."""

    meta: SceneMeta
    views: dict[str, ViewImages]


@dataclass(frozen=True)
class DatasetIndex:
    """The content of dataset.yaml.

    image_size: (W, H) of every image.
    generator: the settings that produced the data set (free-form, for provenance).
    splits: split name -> scene ids.
    complete: False while the generator is still writing scenes (then some are missing).
    """

    image_size: tuple[int, int]
    scene_box: SceneBox
    splits: dict[str, tuple[str, ...]]
    generator: dict
    complete: bool = True


# ---------------------------------------------------------------- paths


def scene_dir(dataset_dir: str | Path, scene_id: str) -> Path:
    return Path(dataset_dir) / "scenes" / scene_id


def is_scene_complete(directory: str | Path) -> bool:
    """A scene is finished once scene.yaml exists (it is written last, atomically)."""
    return (Path(directory) / SCENE_FILE).is_file()


def image_path(directory: str | Path, camera_name: str, kind: str) -> Path:
    """kind: rgb, depth or instance."""
    return Path(directory) / f"{camera_name}.{kind}.png"


# ---------------------------------------------------------------- writing


def write_scene(directory: str | Path, record: SceneRecord) -> None:
    """Write one scene; scene.yaml goes last and atomically so a crash leaves it unfinished."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    for camera in record.meta.cameras:
        if camera.name not in record.views:
            raise ValueError(f"scene {record.meta.scene_id}: no images for camera {camera.name!r}")
        _write_view(directory, camera, record.views[camera.name])
    _write_meshes(directory / "objects.npz", record.meta.objects)
    _write_yaml_atomic(directory / SCENE_FILE, _meta_to_dict(record.meta))


def write_dataset_index(dataset_dir: str | Path, index: DatasetIndex) -> None:
    content = {
        "format_version": FORMAT_VERSION,
        "complete": bool(index.complete),
        "image_size": [int(v) for v in index.image_size],
        "scene_box": _box_to_dict(index.scene_box),
        "generator": index.generator,
        "splits": {name: list(ids) for name, ids in index.splits.items()},
    }
    Path(dataset_dir).mkdir(parents=True, exist_ok=True)
    _write_yaml_atomic(Path(dataset_dir) / INDEX_FILE, content)


def _write_view(directory: Path, camera: Camera, view: ViewImages) -> None:
    shape = (camera.height, camera.width)
    for what, array, expected in (("rgb", view.rgb, shape + (3,)), ("depth", view.depth, shape), ("instance", view.instance, shape)):
        if array.shape != expected:
            raise ValueError(f"camera {camera.name!r} {what}: expected shape {expected}, got {array.shape}")
    depth_mm = np.nan_to_num(view.depth.astype(np.float64) * DEPTH_UNITS_PER_METRE, nan=0.0)
    depth_mm = np.clip(np.round(depth_mm), 0, np.iinfo(np.uint16).max).astype(np.uint16)
    _imwrite(image_path(directory, camera.name, "rgb"), cv2.cvtColor(view.rgb.astype(np.uint8), cv2.COLOR_RGB2BGR))
    _imwrite(image_path(directory, camera.name, "depth"), depth_mm)
    _imwrite(image_path(directory, camera.name, "instance"), view.instance.astype(np.uint8))


def _imwrite(path: Path, image: np.ndarray) -> None:
    ok, encoded = cv2.imencode(".png", image)
    if not ok:
        raise OSError(f"could not encode {path}")
    path.write_bytes(encoded.tobytes())


def _write_meshes(path: Path, objects: tuple[ObjectRecord, ...]) -> None:
    """An .npz written with fixed zip timestamps (np.savez stamps the current time)."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for obj in objects:
            for key, array in ((f"{obj.object_id}.vertices", obj.vertices.astype(np.float32)), (f"{obj.object_id}.faces", obj.faces.astype(np.int32))):
                buffer = io.BytesIO()
                np.lib.format.write_array(buffer, np.ascontiguousarray(array), allow_pickle=False)
                info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                archive.writestr(info, buffer.getvalue())


def _write_yaml_atomic(path: Path, content: dict) -> None:
    temporary = path.with_suffix(path.suffix + ".tmp")
    temporary.write_text(yaml.dump(content, Dumper=_Dumper, sort_keys=False, default_flow_style=None, width=1000))
    os.replace(temporary, path)


def _meta_to_dict(meta: SceneMeta) -> dict:
    return {
        "format_version": FORMAT_VERSION,
        "scene_id": meta.scene_id,
        "scene_seed": int(meta.scene_seed),
        "frame_id": meta.frame_id,
        "scene_box": _box_to_dict(meta.scene_box),
        "cameras": [_camera_to_dict(camera, role) for camera, role in zip(meta.cameras, meta.roles)],
        "objects": [
            {
                "id": int(obj.object_id),
                "shape": obj.shape,
                "params": {name: float(value) for name, value in obj.params.items()},
                "color": [float(c) for c in obj.color],
                "pose": obj.pose.tolist(),
            }
            for obj in meta.objects
        ],
    }


def _camera_to_dict(camera: Camera, role: str) -> dict:
    return {
        "name": camera.name,
        "role": role,
        "width": int(camera.width),
        "height": int(camera.height),
        "K": camera.K.tolist(),
        "dist": camera.dist.tolist(),
        "cam_to_world": camera.cam_to_world.tolist(),
    }


def _box_to_dict(box: SceneBox) -> dict:
    return {"center": [float(c) for c in box.center], "half_extent": float(box.half_extent)}


# ---------------------------------------------------------------- reading


def read_dataset_index(dataset_dir: str | Path) -> DatasetIndex:
    path = Path(dataset_dir) / INDEX_FILE
    content = _read_yaml(path)
    fields = _Fields(content, path)
    splits = fields.get("splits", dict)
    unknown = set(splits) - set(SPLITS)
    if unknown:
        raise DatasetFormatError(f"{path}: field 'splits' has unknown splits {sorted(unknown)}, expected {SPLITS}")
    width, height = fields.get("image_size", list)
    return DatasetIndex(
        image_size=(int(width), int(height)),
        scene_box=_box_from_dict(fields.get("scene_box", dict), path),
        splits={name: tuple(str(i) for i in (splits.get(name) or ())) for name in SPLITS},
        generator=content.get("generator") or {},
        complete=bool(content.get("complete", True)),
    )


def read_scene_meta(directory: str | Path, *, with_meshes: bool = True) -> SceneMeta:
    """Cameras, roles, objects and scene box of one scene, without its images.

    with_meshes=False skips objects.npz (faster); the objects then have empty vertices/faces.
    """
    directory = Path(directory)
    path = directory / SCENE_FILE
    fields = _Fields(_read_yaml(path), path)
    meshes = _read_meshes(directory / "objects.npz") if with_meshes else {}
    cameras, roles = [], []
    for index, entry in enumerate(fields.get("cameras", list)):
        camera, role = _camera_from_dict(entry, f"{path}: camera {index}")
        cameras.append(camera)
        roles.append(role)
    objects = tuple(_object_from_dict(entry, meshes, f"{path}: object {index}") for index, entry in enumerate(fields.get("objects", list)))
    return SceneMeta(
        scene_id=str(fields.get("scene_id", str)),
        scene_seed=int(fields.get("scene_seed", int)),
        cameras=tuple(cameras),
        roles=tuple(roles),
        objects=objects,
        scene_box=_box_from_dict(fields.get("scene_box", dict), path),
        frame_id=str(fields.content.get("frame_id", "world")),
    )


def read_view(directory: str | Path, camera: Camera) -> ViewImages:
    """The three images of one camera of a scene (the lazy path: read only what you use)."""
    rgb = _imread(image_path(directory, camera.name, "rgb"), cv2.IMREAD_COLOR)
    depth_mm = _imread(image_path(directory, camera.name, "depth"), cv2.IMREAD_UNCHANGED)
    instance = _imread(image_path(directory, camera.name, "instance"), cv2.IMREAD_UNCHANGED)
    for what, image in (("rgb", rgb), ("depth", depth_mm), ("instance", instance)):
        if image.shape[:2] != (camera.height, camera.width):
            raise DatasetFormatError(
                f"{image_path(directory, camera.name, what)}: size {image.shape[1]}x{image.shape[0]} differs from camera {camera.name!r} ({camera.width}x{camera.height})"
            )
    depth = depth_mm.astype(np.float32) / np.float32(DEPTH_UNITS_PER_METRE)
    depth[depth_mm == 0] = np.nan
    return ViewImages(rgb=cv2.cvtColor(rgb, cv2.COLOR_BGR2RGB), depth=depth, instance=instance)


def read_scene(directory: str | Path) -> SceneRecord:
    meta = read_scene_meta(directory)
    return SceneRecord(meta=meta, views={camera.name: read_view(directory, camera) for camera in meta.cameras})


def _imread(path: Path, flags: int) -> np.ndarray:
    image = cv2.imread(str(path), flags)
    if image is None:
        raise DatasetFormatError(f"{path}: missing or not a readable PNG")
    return image


def _read_yaml(path: Path) -> dict:
    if not path.is_file():
        raise DatasetFormatError(f"{path}: file not found")
    content = yaml.load(path.read_text(), Loader=_Loader)
    if not isinstance(content, dict):
        raise DatasetFormatError(f"{path}: expected a mapping at the top level")
    version = content.get("format_version")
    if version != FORMAT_VERSION:
        raise DatasetFormatError(f"{path}: format_version {version!r}, this code reads version {FORMAT_VERSION}")
    return content


def _read_meshes(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise DatasetFormatError(f"{path}: file not found")
    with np.load(path, allow_pickle=False) as archive:
        return {key: archive[key] for key in archive.files}


class _Fields:
    """Reads required fields of one YAML mapping, naming the file and field when one is wrong."""

    def __init__(self, content: dict, where: str | Path) -> None:
        self.content = content
        self.where = where

    def get(self, name: str, kind: type):
        if not isinstance(self.content, dict) or name not in self.content:
            raise DatasetFormatError(f"{self.where}: missing field {name!r}")
        value = self.content[name]
        if kind in (int, float) and isinstance(value, (int, float)) and not isinstance(value, bool):
            return value
        if not isinstance(value, kind):
            raise DatasetFormatError(f"{self.where}: field {name!r} should be a {kind.__name__}, got {type(value).__name__}")
        return value

    def array(self, name: str, shape: tuple[int, ...] | None) -> np.ndarray:
        try:
            array = np.asarray(self.get(name, list), dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise DatasetFormatError(f"{self.where}: field {name!r} is not numeric ({error})") from None
        if shape is not None and array.shape != shape:
            raise DatasetFormatError(f"{self.where}: field {name!r} should have shape {shape}, got {array.shape}")
        if not np.all(np.isfinite(array)):
            raise DatasetFormatError(f"{self.where}: field {name!r} contains NaN or infinite values")
        return array


def _camera_from_dict(entry: dict, where: str) -> tuple[Camera, str]:
    fields = _Fields(entry, where)
    role = fields.get("role", str)
    if role not in ROLES:
        raise DatasetFormatError(f"{where}: field 'role' is {role!r}, expected one of {ROLES}")
    try:
        camera = Camera(
            name=fields.get("name", str),
            width=int(fields.get("width", int)),
            height=int(fields.get("height", int)),
            K=fields.array("K", (3, 3)),
            cam_to_world=fields.array("cam_to_world", (4, 4)),
            dist=fields.array("dist", None),
        )
    except ValueError as error:
        raise DatasetFormatError(f"{where}: {error}") from None
    return camera, role


def _object_from_dict(entry: dict, meshes: dict[str, np.ndarray], where: str) -> ObjectRecord:
    fields = _Fields(entry, where)
    object_id = int(fields.get("id", int))
    vertices = meshes.get(f"{object_id}.vertices", np.zeros((0, 3), np.float32))
    faces = meshes.get(f"{object_id}.faces", np.zeros((0, 3), np.int32))
    return ObjectRecord(
        object_id=object_id,
        shape=fields.get("shape", str),
        params={str(k): float(v) for k, v in fields.get("params", dict).items()},
        color=tuple(float(c) for c in fields.array("color", (3,))),
        pose=fields.array("pose", (4, 4)),
        vertices=vertices,
        faces=faces,
    )


def _box_from_dict(entry: dict, where: str | Path) -> SceneBox:
    fields = _Fields(entry, f"{where}: scene_box")
    return SceneBox(center=tuple(float(c) for c in fields.array("center", (3,))), half_extent=float(fields.get("half_extent", float)))
