"""Torch datasets over stored scenes: what training and evaluation feed the model.

A scene is read through a `SceneSource` (our on-disk format in `data.format`, or the public
uORF data in `data.uorf`) and turned into model units here, the one place where that happens
for stored data: poses and depth go through the scene's `SceneBox`, ray directions are unit
vectors (a uniform scale leaves them unchanged), depth becomes distance along the ray.

Training samples (`SceneRayDataset`) hold a scene's source views and `ray_batch` target rays
drawn from the pixels of its target views (by default every view, source and novel, as the
paper samples its target views). `collate` pads the varying number of source views of a batch
(rig jitter gives 3-6 cameras) and builds `view_mask`. `SceneRayDataset.full_scene` gives every
pixel of every view for evaluation.

Which rays a sample draws is a pure function of (dataset seed, draw id), so a resumed run that
replays the same draw ids (see `training.distributed.StepBatchSampler`) sees the same rays.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, Sequence

import cv2
import numpy as np
import torch
from torch import Tensor

from slotlifter_node.config import DataConfig
from slotlifter_node.data.format import (
    INDEX_FILE,
    DatasetFormatError,
    SceneMeta,
    ViewImages,
    read_dataset_index,
    read_scene_meta,
    read_view,
    scene_dir,
)
from slotlifter_node.data.pseudo_label_files import NO_LABEL, read_scene_labels
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.types import LocalityBox, Rays, SourceViews

class SceneSource(Protocol):
    """Read access to a collection of scenes, whatever their files look like."""

    def __len__(self) -> int: ...

    def meta(self, index: int) -> SceneMeta: ...

    def view(self, index: int, camera: Camera) -> ViewImages: ...


class FormatScenes:
    """The scenes of one split of a data set in our format (`data.format`)."""

    def __init__(self, root: str | Path, split: str) -> None:
        self.root = Path(root)
        index = read_dataset_index(self.root)
        if split not in index.splits:
            raise DatasetFormatError(f"{self.root}: no split {split!r}; splits are {sorted(index.splits)}")
        self.scene_ids = index.splits[split]
        if not self.scene_ids:
            raise DatasetFormatError(f"{self.root}: split {split!r} has no scenes")

    def __len__(self) -> int:
        return len(self.scene_ids)

    def meta(self, index: int) -> SceneMeta:
        return read_scene_meta(scene_dir(self.root, self.scene_ids[index]), with_meshes=False)

    def view(self, index: int, camera: Camera) -> ViewImages:
        return read_view(scene_dir(self.root, self.scene_ids[index]), camera)


class SceneSubset:
    """Some scenes of a `SceneSource`, by index, in the order given."""

    def __init__(self, scenes: SceneSource, indices: Sequence[int]) -> None:
        self.scenes = scenes
        self.indices = tuple(indices)

    def __len__(self) -> int:
        return len(self.indices)

    def meta(self, index: int) -> SceneMeta:
        return self.scenes.meta(self.indices[index])

    def view(self, index: int, camera: Camera) -> ViewImages:
        return self.scenes.view(self.indices[index], camera)


def open_scenes(root: str | Path, split: str, *, num_source_views: int = 1) -> SceneSource:
    """The scenes of `split` under `root`: our format when root has a dataset.yaml, otherwise
    uORF-format data (whose first `num_source_views` views of a scene are its source views)."""
    if (Path(root) / INDEX_FILE).is_file():
        return FormatScenes(root, split)
    from slotlifter_node.data.uorf import UorfScenes

    return UorfScenes(root, split, num_source_views=num_source_views)


# ---------------------------------------------------------------- samples


@dataclass(frozen=True)
class SourceImages:
    """The source views of one scene (unbatched; `collate` batches them into `SourceViews`).

    names: camera names, in order.
    images: [V, 3, H, W] RGB in [0, 1], undistorted.
    intrinsics: [V, 3, 3] pixels, for H x W.
    cam_to_world: [V, 4, 4] model units.
    depth: [V, H, W] z-depth along each optical axis, model units, NaN where nothing was hit
        (training's slot guidance, and the encoder's input where it takes depth).
    """

    names: tuple[str, ...]
    images: Tensor
    intrinsics: Tensor
    cam_to_world: Tensor
    depth: Tensor

    def batched(self) -> SourceViews:
        """This scene alone as a batch of one."""
        return collate_sources([self])


@dataclass(frozen=True)
class TargetRays:
    """Rays with what the camera saw along them (one scene, unbatched).

    origins, directions: [R, 3] model units, unit directions.
    rgb: [R, 3] in [0, 1].
    depth: [R] distance along the ray to the surface, model units; NaN where nothing was hit.
    instance: [R] int64 ground-truth instance id, 0 = table and background.
    pseudo_label: [R] int64 slot id of a pseudo-label (`data.pseudo_label_files`), NO_LABEL
        where the view has none.
    """

    origins: Tensor
    directions: Tensor
    rgb: Tensor
    depth: Tensor
    instance: Tensor
    pseudo_label: Tensor

    def rays(self, near: float, far: float) -> Rays:
        """As the model's batch-of-one `Rays`, with the data config's near and far."""
        return _rays(self.origins[None], self.directions[None], near, far)


@dataclass(frozen=True)
class TrainingSample:
    """source_pseudo_label: [V, H, W] int64 pseudo-label of each source view at the target size,
    NO_LABEL where its camera has none (self-training of slot attention)."""

    scene_id: str
    source: SourceImages
    target: TargetRays
    source_pseudo_label: Tensor


@dataclass(frozen=True)
class Batch:
    """A collated training batch.

    source: the padded source views ([B, V_max, ...], `view_mask` marks real views).
    rays: [B, R] target rays.
    target_rgb: [B, R, 3]; target_depth: [B, R] (NaN = no surface); target_instance: [B, R];
    target_pseudo_label: [B, R] (NO_LABEL where none).
    source_pseudo_label: [B, V_max, H, W] the source views' pseudo-labels at the target size
    (NO_LABEL where none and in padded views).
    The source views' depth is `source.depth` (NaN = no surface or padded view).
    """

    scene_ids: tuple[str, ...]
    source: SourceViews
    rays: Rays
    target_rgb: Tensor
    target_depth: Tensor
    target_instance: Tensor
    target_pseudo_label: Tensor
    source_pseudo_label: Tensor

    def to(self, device: torch.device | str) -> "Batch":
        return Batch(
            self.scene_ids,
            self.source.to(device),
            self.rays.to(device),
            self.target_rgb.to(device),
            self.target_depth.to(device),
            self.target_instance.to(device),
            self.target_pseudo_label.to(device),
            self.source_pseudo_label.to(device),
        )


@dataclass(frozen=True)
class FullView:
    """Every pixel of one view, for evaluation: `target` holds its H*W rays in row-major order."""

    name: str
    role: str
    height: int
    width: int
    target: TargetRays


@dataclass(frozen=True)
class FullScene:
    scene_id: str
    source: SourceImages
    views: tuple[FullView, ...]


# ---------------------------------------------------------------- the dataset


class SceneRayDataset(torch.utils.data.Dataset):
    """Training samples (and full views for evaluation) of the scenes of a `SceneSource`.

    data: the run's `DataConfig`: images are resized to its (H, W), rays get its near/far.
    ray_batch: target rays per training sample.
    target_roles: camera roles whose pixels training rays are drawn from.
    max_source_views: use at most this many source cameras (the first ones); None = all.
    seed: with a sample's draw id, fixes which rays it draws.
    object_rays: (fraction, box): draw this fraction of each sample's rays from pixels whose
        target depth puts their surface inside the locality box (model units), the rest uniformly
        (all uniformly in a scene where no pixel qualifies); None = all uniform.
    pseudo_labels: a pseudo-label folder whose labels the target rays carry (NO_LABEL for scenes
        and cameras it does not label); None = none.
    boundary_ray_fraction: draw this fraction of each sample's rays from the pixels where the
        pseudo-labels put two objects next to each other (`label_boundaries`), on top of the
        object rays; none in a scene without such pixels. Needs `pseudo_labels`.
    per_object_ray_fraction: draw this fraction of each sample's rays so that every object the
        pseudo-labels mark in a view is equally likely, whatever its size (`per_object_weights`);
        none in a scene without labelled objects. Needs `pseudo_labels`.
    """

    def __init__(
        self,
        scenes: SceneSource,
        data: DataConfig,
        *,
        ray_batch: int,
        target_roles: Sequence[str] = ("source", "novel"),
        max_source_views: int | None = None,
        seed: int = 0,
        object_rays: tuple[float, LocalityBox] | None = None,
        pseudo_labels: Path | None = None,
        boundary_ray_fraction: float = 0.0,
        per_object_ray_fraction: float = 0.0,
    ) -> None:
        object_fraction = object_rays[0] if object_rays is not None else 0.0
        if not 0.0 <= object_fraction <= 1.0:
            raise ValueError(f"SceneRayDataset: object ray fraction must be in [0, 1], got {object_fraction!r}")
        for name, share, before in (
            ("boundary", boundary_ray_fraction, object_fraction),
            ("per-object", per_object_ray_fraction, object_fraction + boundary_ray_fraction),
        ):
            if not 0.0 <= share <= 1.0 - before:
                raise ValueError(f"SceneRayDataset: {name} ray fraction must be in [0, 1 - the shares before it {before}], got {share!r}")
            if share > 0 and pseudo_labels is None:
                raise ValueError(f"SceneRayDataset: {name} rays are drawn from pseudo-labels; give a pseudo-label folder")
        self.scenes = scenes
        self.source_size = data.image_size
        self.height, self.width = data.target_size or data.image_size
        self.near, self.far = data.near, data.far
        self.ray_batch = ray_batch
        self.target_roles = tuple(target_roles)
        self.max_source_views = max_source_views
        self.seed = seed
        self.object_rays = object_rays
        self.pseudo_labels = pseudo_labels
        self.boundary_ray_fraction = boundary_ray_fraction
        self.per_object_ray_fraction = per_object_ray_fraction

    def __len__(self) -> int:
        return len(self.scenes)

    def __getitem__(self, key: int | tuple[int, int]) -> TrainingSample:
        """key: a scene index, or (scene index, draw id) as `StepBatchSampler` yields them."""
        index, draw = key if isinstance(key, tuple) else (key, key)
        meta = self.scenes.meta(index)
        rng = np.random.default_rng([self.seed, draw])
        views = [self.resized_view(index, camera) for camera, role in zip(meta.cameras, meta.roles) if role in self.target_roles]
        if not views:
            raise DatasetFormatError(f"scene {meta.scene_id}: no camera with a role in {self.target_roles}")
        pixels_per_view = self.height * self.width
        labels = self._labels(meta.scene_id)
        chosen = self._draw_pixels(rng, views, meta, labels)
        parts = [
            _target_rays(camera, images, chosen[chosen // pixels_per_view == v] % pixels_per_view, meta, labels.get(camera.name))
            for v, (camera, images) in enumerate(views)
        ]
        target = TargetRays(*(torch.cat(tensors) for tensors in zip(*(_fields(part) for part in parts))))
        source_cameras = meta.source_cameras[: self.max_source_views]
        no_label = np.full((self.height, self.width), NO_LABEL)
        source_labels = np.stack([labels.get(camera.name, no_label).astype(np.int64) for camera in source_cameras])
        return TrainingSample(meta.scene_id, self._source(index, meta), target, torch.from_numpy(source_labels))

    def _labels(self, scene_id: str) -> dict[str, np.ndarray]:
        """{camera name: (H, W) pseudo-label} of a scene; {} without a pseudo-label folder."""
        if self.pseudo_labels is None:
            return {}
        labels = read_scene_labels(self.pseudo_labels, scene_id)
        for name, label in labels.items():
            if label.shape != (self.height, self.width):
                raise DatasetFormatError(
                    f"{self.pseudo_labels}: scene {scene_id} camera {name}: pseudo-label of {label.shape}, targets are {(self.height, self.width)}"
                )
        return labels

    def _draw_pixels(
        self, rng: np.random.Generator, views: list[tuple[Camera, ViewImages]], meta: SceneMeta, labels: dict[str, np.ndarray]
    ) -> np.ndarray:
        """ray_batch flat indices into the views' pixels, concatenated view after view: the object,
        boundary and per-object rays' shares from their pixels, the rest uniformly."""
        total = len(views) * self.height * self.width
        fraction, box = self.object_rays or (0.0, None)
        no_label = np.full((self.height, self.width), NO_LABEL)
        view_labels = [labels.get(camera.name, no_label) for camera, _ in views]
        pools = []
        if fraction > 0:
            inside = np.concatenate([self._inside_box(camera, images, meta, box) for camera, images in views])
            pools.append((fraction, inside.astype(np.float64)))
        if self.boundary_ray_fraction > 0:
            pools.append((self.boundary_ray_fraction, np.concatenate([label_boundaries(label).ravel() for label in view_labels]).astype(np.float64)))
        if self.per_object_ray_fraction > 0:
            pools.append((self.per_object_ray_fraction, np.concatenate([per_object_weights(label) for label in view_labels])))
        counts = [round(share * self.ray_batch) if weights.any() else 0 for share, weights in pools]
        uniform = rng.choice(total, size=self.ray_batch - sum(counts), replace=total < self.ray_batch - sum(counts))
        drawn = [_draw_weighted(rng, weights, count) for (_, weights), count in zip(pools, counts) if count]
        return np.concatenate([uniform, *drawn])

    def _inside_box(self, camera: Camera, images: ViewImages, meta: SceneMeta, box: LocalityBox) -> np.ndarray:
        """(H*W,) bool: pixels whose measured surface lies inside the locality box."""
        rays = _target_rays(camera, images, np.arange(self.height * self.width), meta)
        points = rays.origins + rays.directions * rays.depth[:, None]
        finite = torch.isfinite(points).all(dim=-1)
        return (finite & ~box.outside(torch.nan_to_num(points))).numpy()

    def full_scene(self, index: int) -> FullScene:
        """Source views and every pixel of every camera (source and novel) of one scene."""
        meta = self.scenes.meta(index)
        labels = self._labels(meta.scene_id)
        views = []
        for camera, role in zip(meta.cameras, meta.roles):
            resized, images = self.resized_view(index, camera)
            all_pixels = np.arange(self.height * self.width)
            target = _target_rays(resized, images, all_pixels, meta, labels.get(camera.name))
            views.append(FullView(camera.name, role, self.height, self.width, target))
        return FullScene(meta.scene_id, self._source(index, meta), tuple(views))

    def _source(self, index: int, meta: SceneMeta) -> SourceImages:
        cameras = meta.source_cameras[: self.max_source_views]
        if not cameras:
            raise DatasetFormatError(f"scene {meta.scene_id}: no camera with role 'source'")
        images, intrinsics, poses, depths = [], [], [], []
        for camera in cameras:
            resized, view = self.resized_view(index, camera, self.source_size)
            rgb = cv2.undistort(view.rgb, resized.K, resized.dist) if resized.has_distortion else view.rgb
            images.append(torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float() / 255.0)
            intrinsics.append(torch.from_numpy(resized.K).float())
            poses.append(torch.from_numpy(meta.scene_box.pose_to_model(resized.cam_to_world)).float())
            depths.append(torch.from_numpy(meta.scene_box.distance_to_model(view.depth.astype(np.float32))).float())
        names = tuple(c.name for c in cameras)
        return SourceImages(names, torch.stack(images), torch.stack(intrinsics), torch.stack(poses), torch.stack(depths))

    def resized_view(self, index: int, camera: Camera, size_hw: tuple[int, int] | None = None) -> tuple[Camera, ViewImages]:
        """The camera and its images at (H, W) `size_hw` (default: the target size)."""
        height, width = size_hw or (self.height, self.width)
        view = self.scenes.view(index, camera)
        if (camera.height, camera.width) == (height, width):
            return camera, view
        size = (width, height)
        resized = ViewImages(
            rgb=cv2.resize(view.rgb, size, interpolation=cv2.INTER_AREA),
            # nearest neighbour: averaging depths or ids across an object edge invents surfaces
            depth=cv2.resize(view.depth, size, interpolation=cv2.INTER_NEAREST),
            instance=cv2.resize(view.instance, size, interpolation=cv2.INTER_NEAREST),
        )
        return camera.resized(width, height), resized


def label_boundaries(labels: np.ndarray) -> np.ndarray:
    """(H, W) bool from (H, W) segment ids: object pixels (id > 0) with a pixel of another object
    among their 8 neighbours - where touching objects meet, the partition's errors sit (model
    card, session 30). Background and NO_LABEL pixels are never boundaries."""
    ids = labels.astype(np.int64)
    padded = np.pad(ids, 1, constant_values=NO_LABEL)
    height, width = ids.shape
    boundary = np.zeros(ids.shape, dtype=bool)
    for dy in range(3):
        for dx in range(3):
            neighbour = padded[dy : dy + height, dx : dx + width]
            boundary |= (neighbour > 0) & (neighbour != ids)
    return boundary & (ids > 0)


def per_object_weights(labels: np.ndarray) -> np.ndarray:
    """(H*W,) from (H, W) segment ids: each object (id > 0) weighs 1 in all, spread evenly over its
    pixels; background and NO_LABEL pixels 0. Rays drawn by area skip small objects, which the
    partition merges into their neighbours (model card, session 44)."""
    ids = labels.astype(np.int64).ravel()
    weights = np.zeros(ids.shape)
    objects = ids > 0
    _, segment, areas = np.unique(ids[objects], return_inverse=True, return_counts=True)
    weights[objects] = 1.0 / areas[segment]
    return weights


def _draw_weighted(rng: np.random.Generator, weights: np.ndarray, count: int) -> np.ndarray:
    """count flat indices among the pixels of nonzero weight: uniformly among them (without
    replacement while there are enough) when the weights are equal, else in proportion to them."""
    pixels = np.flatnonzero(weights)
    if np.all(weights[pixels] == weights[pixels[0]]):
        return rng.choice(pixels, size=count, replace=pixels.size < count)
    # with replacement: a small object's few pixels must be able to carry its whole share
    return rng.choice(pixels, size=count, replace=True, p=weights[pixels] / weights[pixels].sum())


def _target_rays(camera: Camera, view: ViewImages, flat_pixels: np.ndarray, meta: SceneMeta, labels: np.ndarray | None = None) -> TargetRays:
    """Rays through the given row-major pixel indices of one view, in model units; labels: the
    view's (H, W) pseudo-label, None = none."""
    rows, cols = np.divmod(flat_pixels, camera.width)
    pixels = np.stack([cols + 0.5, rows + 0.5], axis=-1)
    origins, directions = camera.pixel_rays(pixels)
    # stored depth is z along the optical axis; the model renders distance along the ray
    z = view.depth[rows, cols].astype(np.float64)
    distance = z / (directions @ camera.cam_to_world[:3, 2])
    box = meta.scene_box
    return TargetRays(
        origins=torch.from_numpy(box.points_to_model(origins)).float(),
        directions=torch.from_numpy(directions).float(),
        rgb=torch.from_numpy(view.rgb[rows, cols]).float() / 255.0,
        depth=torch.from_numpy(box.distance_to_model(distance)).float(),
        instance=torch.from_numpy(view.instance[rows, cols].astype(np.int64)),
        pseudo_label=torch.full((len(rows),), NO_LABEL) if labels is None else torch.from_numpy(labels[rows, cols].astype(np.int64)),
    )


def _fields(target: TargetRays) -> tuple[Tensor, ...]:
    return target.origins, target.directions, target.rgb, target.depth, target.instance, target.pseudo_label


def _rays(origins: Tensor, directions: Tensor, near: float, far: float) -> Rays:
    shape = origins.shape[:-1]
    return Rays(origins, directions, torch.full(shape, float(near)), torch.full(shape, float(far)))


# ---------------------------------------------------------------- batching


def collate_sources(sources: Sequence[SourceImages]) -> SourceViews:
    """Batch source views, padding to the largest V. Padded views get an identity pose and
    intrinsics (so nothing divides by zero) and view_mask False, which the model ignores."""
    num_views = max(source.images.shape[0] for source in sources)
    height, width = sources[0].images.shape[-2:]
    batch = len(sources)
    images = torch.zeros(batch, num_views, 3, height, width)
    intrinsics = torch.eye(3).repeat(batch, num_views, 1, 1)
    cam_to_world = torch.eye(4).repeat(batch, num_views, 1, 1)
    view_mask = torch.zeros(batch, num_views, dtype=torch.bool)
    for b, source in enumerate(sources):
        if source.images.shape[-2:] != (height, width):
            raise ValueError(f"collate: source images of {tuple(source.images.shape[-2:])} and {(height, width)} in one batch")
        v = source.images.shape[0]
        images[b, :v], intrinsics[b, :v], cam_to_world[b, :v], view_mask[b, :v] = source.images, source.intrinsics, source.cam_to_world, True
    return SourceViews(images, intrinsics, cam_to_world, view_mask, _padded_views([source.depth for source in sources], num_views, float("nan")))


def _padded_views(per_scene: Sequence[Tensor], num_views: int, fill: float | int) -> Tensor:
    """[V, H, W] per scene -> [B, num_views, H, W], `fill` in padded views."""
    padded = torch.full((len(per_scene), num_views) + tuple(per_scene[0].shape[-2:]), fill, dtype=per_scene[0].dtype)
    for b, views in enumerate(per_scene):
        padded[b, : views.shape[0]] = views
    return padded


def make_collate(near: float, far: float):
    """A DataLoader `collate_fn` giving a `Batch` with the data config's near/far on every ray."""

    def collate(samples: Sequence[TrainingSample]) -> Batch:
        targets = [sample.target for sample in samples]
        return Batch(
            scene_ids=tuple(sample.scene_id for sample in samples),
            source=collate_sources([sample.source for sample in samples]),
            rays=_rays(torch.stack([t.origins for t in targets]), torch.stack([t.directions for t in targets]), near, far),
            target_rgb=torch.stack([t.rgb for t in targets]),
            target_depth=torch.stack([t.depth for t in targets]),
            target_instance=torch.stack([t.instance for t in targets]),
            target_pseudo_label=torch.stack([t.pseudo_label for t in targets]),
            source_pseudo_label=_padded_views(
                [s.source_pseudo_label for s in samples], max(s.source_pseudo_label.shape[0] for s in samples), NO_LABEL
            ),
        )

    return collate
