"""The perception pipeline: one `FrameSet` in, `SceneObjects` out.

Stages, each timed into `SceneObjects.timings`:
    encode       check the frame set, remap images to the model's pinhole input, encode once
    render       depth, opacity and slot probabilities at every source camera (render resolution)
    postprocess  labels at native resolution (optionally snapped to each camera image's edges:
                 `mask_refinement`), the table plane, objects (per slot, or with depth
                 from every camera the measured surfaces divided among the slots:
                 `segments.py`), clouds cleaned in open3d, track ids
World <-> model units happen only through the `SceneBox`; everything published is in metres.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import cv2
import numpy as np
import torch

from slotlifter_node.config import Preset
from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.frames import FrameSet, ObjectResult, SceneObjects
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import Rig
from slotlifter_node.geometry.scene_box import SceneBox
from slotlifter_node.perception.clouds import (
    Cloud,
    CloudConfig,
    clean_cloud,
    fit_plane,
    label_images,
    object_result,
    points_along_rays,
    voxel_groups,
)
from slotlifter_node.perception.depth import MeasuredDepth, measure, measured_ray_distance, nearest_resized, pinhole_depth
from slotlifter_node.perception.inputs import PerceptionInputError, PreparedView, prepare_view, validate_frame_set
from slotlifter_node.perception.mask_refinement import MaskRefinement, refine_probabilities
from slotlifter_node.perception.masks import label_probabilities, native_label_probabilities
from slotlifter_node.perception.rendering import (
    RayInterval,
    SurfaceSampling,
    ViewRender,
    batch_tensor,
    render_views,
    render_views_surface_guided,
    with_slots_at_surfaces,
)
from slotlifter_node.perception.segments import MeasuredSlots, Segment, SegmentConfig, depth_segments
from slotlifter_node.perception.surface_masks import SurfaceMasks, SurfaceRenderer
from slotlifter_node.perception.tracking import Detection, Tracker, TrackingConfig
from slotlifter_node.precision import PRECISIONS, autocast, compute_dtype
from slotlifter_node.types import SourceViews


@dataclass(frozen=True)
class PerceptionConfig:
    """Everything the pipeline decides that is not learned."""

    render_size: tuple[int, int] = (64, 64)
    """(h, w) at which depth and slot probabilities are rendered per camera."""
    opacity_threshold: float = 0.5
    """A pixel contributes a cloud point only if the rendered opacity reaches this."""
    slot_prob_threshold: float = 0.0
    """... and its slot's probability reaches this (it is the argmax slot in any case). 0: the
    shipped model's slot probabilities are soft (median 0.33 on one scene's object pixels); on 4 held-out
    benchmark scenes 0.6 kept so few points that most slots were dropped: mask IoU 0.22 at 0.6,
    0.41 at 0.45, 0.55 at 0.3, 0.56 at 0 (`benchmarks/perception_quality.py --scenes 4
    --slot-prob-threshold T`, session 6)."""
    min_pixels: int = 12
    """A slot whose argmax mask covers fewer render pixels (all cameras together) is dropped."""
    plane_inlier_ratio: float = 0.6
    """The background slot is published only if this share of its points fits one plane."""
    clip_rays_to_box: bool = True
    """Spend the model's samples only inside the scene box (plus `box_margin`)."""
    box_margin: float = 0.1
    """Margin around the scene box's [-1, 1]^3, model units."""
    chunk_size: int = 4096
    """Rays per model call while rendering (bounds memory). Smaller chunks keep the decoder's
    intermediates in cache: on 2 CPU cores 4096 rendered 13-16 % faster than 8192
    (benchmarks/results/bench_render_chunks.md)."""
    surface_sampling: SurfaceSampling | None = field(default_factory=lambda: SurfaceSampling(fine_points=8, background_skip=0.5))
    """Render in two passes: a coarse pass finds the table and the surfaces, then the full
    resolution only where an object may be (`background_skip`) and, with `fine_points`, with few
    samples per ray near the surfaces; None = one pass, every pixel, all the model's samples.
    The default (table skip + 8 fine points, bfloat16) renders a 4-camera frame set at 64x64 in
    0.77 s against 1.95 s with whole rays and 9.08 s for one float32 pass, 0.93 s in all, with
    the same masks where the cameras deliver depth (mask IoU 0.861 / 0.859 / 0.859;
    benchmarks/results/perception_quality.md). From RGB alone the fine points cost a little:
    mask IoU 0.427 against 0.444 with whole rays (session-7 weights, same scenes)."""
    precision: str = "auto"
    """"float32", "bfloat16" (autocast) or "auto": bfloat16 where the device multiplies it natively
    (`slotlifter_node.precision`), float32 elsewhere. With AMX (this machine) bfloat16 renders
    1.7x faster (1.60 s against 2.78 s, 64x64 with the table skip) and labels at least 99.9 % of
    pixels as float32 does."""
    use_measured_depth: bool = True
    """Where a camera delivers a depth image (RGB-D cameras, the simulator; `perception.depth`):
    object clouds are back-projected from it, and pixels on the table plane (within
    `cloud.plane_distance` of a RANSAC fit to the background's points) are background whatever
    the model says. Cameras without depth, and False, use the model's own (rendered) depth. On
    12 held-out simulated scenes, slots only (`depth_segments` off) against RGB only: mask IoU
    0.560 / 0.440, overlap F 0.780 / 0.674, F@1cm 0.736 / 0.564, Chamfer 3.5 / 9.5 mm
    (benchmarks/results/perception_quality.md; simulated depth has no sensor noise). A checkpoint
    that reads depth (`ModelConfig.reads_measured_depth`) is given it too; with False it gets none."""
    warm_start: bool = False
    """Start slot attention from the previous frame set's slots instead of the learned queries.
    Off: with the shipped checkpoint, over the 50-frame-set live-rig sequence, it gave 1 id switch
    as without, and overlap F 0.967 against 0.974 (with `depth_segments`; slots only it gave 24
    switches against 0 and overlap F 0.35 against 0.81 in session 6;
    benchmarks/results/perception_quality.md)."""
    depth_segments: bool = True
    """Where every camera delivers depth: objects are the measured surfaces above the table,
    split into connected clusters and divided among the slots that hold a share of each
    (`perception.segments`). Off, or without depth: one object per slot, its mask the slot's.
    On 12 held-out scenes, against slots only and RANSAC + DBSCAN on the same depth: mask IoU
    0.861 / 0.560 / 0.753, overlap F 0.934 / 0.780 / 0.877, on the 9 scenes with touching
    objects 0.919 / 0.748 / 0.851 (benchmarks/results/perception_quality.md)."""
    mask_refinement: MaskRefinement | None = None
    """Snap each camera's native-resolution labels to its image's colour edges
    (`perception.mask_refinement`); the clouds keep the model's labels, which agree with its
    depth. None (the default): labels as rendered. It helps where masks come from the slots: on 12
    held-out scenes mask IoU 0.440 -> 0.525 and overlap F 0.674 -> 0.732 from RGB alone, slots only
    0.560 -> 0.595 and 0.780 -> 0.801; with `depth_segments` the masks come from the measured
    surfaces and nothing changes (benchmarks/results/perception_quality.md). Off because it costs
    more than the rest of the pipeline: 1.68 s for four 128x128 cameras on the 2 cores
    (benchmarks/results/bench_mask_refinement.md). Refining the render-resolution probabilities
    instead, clouds included, cost F@1cm (0.919 -> 0.899 with depth segments, 0.564 -> 0.512 from
    RGB alone; session 12 of the model card)."""
    surface_masks: SurfaceMasks | None = None
    """Where a camera delivers depth, read its pixels' slot probabilities on a short segment
    around the surface it measured, inside the training's locality box, instead of along the
    whole ray (`perception.surface_masks`; before `mask_refinement`). None (the default): as
    rendered. Off: it raises the model's own FG-ARI where whole rays are rendered (`slotlifter eval
    --surface-masks`, session 35 of the model card), but the pipeline's default already renders
    short segments near the surfaces (`surface_sampling`) and takes the table plane out, and on 24
    held-out scenes it lowered the default's F@1cm 0.889 -> 0.882 and mask IoU 0.851 -> 0.848, slots
    only 0.778 -> 0.772 and 0.684 -> 0.662 (`benchmarks/perception_quality.py --screen --scenes 24`)."""
    cloud: CloudConfig = field(default_factory=CloudConfig)
    segments: SegmentConfig = field(default_factory=SegmentConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)

    def __post_init__(self) -> None:
        if len(self.render_size) != 2 or min(self.render_size) <= 0:
            raise ValueError(f"PerceptionConfig.render_size must be two positive ints (h, w), got {self.render_size!r}")
        for name in ("opacity_threshold", "slot_prob_threshold", "plane_inlier_ratio"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"PerceptionConfig.{name} must be in [0, 1], got {getattr(self, name)!r}")
        if self.min_pixels < 1 or self.chunk_size < 1 or self.box_margin < 0:
            raise ValueError("PerceptionConfig: min_pixels and chunk_size must be >= 1, box_margin >= 0")
        if self.precision not in PRECISIONS:
            raise ValueError(f"PerceptionConfig.precision must be one of {PRECISIONS}, got {self.precision!r}")


class Perception:
    """Decodes frame sets of one rig with one model; keeps track ids between calls.

    model: a `SlotLifter` (put in eval mode here); preset: the preset it was trained with
    (image size, near/far, view count); box: the rig (its workspace's `SceneBox` is used and
    frames from cameras outside the rig are refused) or a `SceneBox` directly.
    """

    def __init__(self, model, preset: Preset, config: PerceptionConfig, box: Rig | SceneBox) -> None:
        self.model = model.eval()
        self.preset = preset
        self.config = config
        self.rig = box if isinstance(box, Rig) else None
        self.scene_box = box.scene_box if isinstance(box, Rig) else box
        self.tracker = Tracker(config.tracking)
        self._previous_slots: torch.Tensor | None = None
        self._device = next(model.parameters()).device
        self.compute_dtype = compute_dtype(config.precision, self._device)
        self._fine_model = _fine_pass_model(model, config.surface_sampling)
        self._surface = None if config.surface_masks is None else SurfaceRenderer.of(self.model, preset.train, config.surface_masks)
        # a single-view lifting layer has no way to combine cameras
        self.max_views = 1 if preset.model.lifting.view_aggregation == "single" else None

    @classmethod
    def from_checkpoint(cls, path, rig: Rig, config: PerceptionConfig = PerceptionConfig(), map_location: str = "cpu") -> "Perception":
        """The pipeline around a trained checkpoint (`training.checkpoint` format) for `rig`."""
        from slotlifter_node.training.checkpoint import load_checkpoint

        model, preset, _ = load_checkpoint(path, map_location)
        return cls(model, preset, config, rig)

    def reset(self) -> None:
        """Forget tracks and warm-start slots (a new scene, a moved rig)."""
        self.tracker = Tracker(self.config.tracking)
        self._previous_slots = None

    def process(self, frame_set: FrameSet) -> SceneObjects:
        """Decode one frame set; raises `PerceptionInputError` (and changes no state) on bad input."""
        if self._device.type == "cpu":
            configure_cpu_runtime()
        start = time.perf_counter()
        self._validate(frame_set)
        views = [prepare_view(name, frame, *self.preset.data.image_size) for name, frame in frame_set.frames.items()]
        with torch.inference_mode(), autocast(self._device, self.compute_dtype):
            encoding = self.model.encode_scene(self._source_views(views, frame_set), init_slots=self._warm_start_slots())
        encoded = time.perf_counter()

        render_height, render_width = self.config.render_size
        render_cameras = [view.pinhole.resized(render_width, render_height) for view in views]
        with autocast(self._device, self.compute_dtype):
            renders = self._render(encoding, render_cameras)
            if self._surface is not None:
                distances = [self._measured_distance(view, frame_set, camera) for view, camera in zip(views, render_cameras)]
                renders = with_slots_at_surfaces(self._surface, encoding, renders, distances, self.scene_box, self.config.chunk_size)
        rendered = time.perf_counter()

        objects, background, labels = self._postprocess(views, renders, frame_set)
        if self.config.warm_start:
            self._previous_slots = encoding.slots[:, 1:]
        done = time.perf_counter()
        return SceneObjects(
            objects=objects,
            background=background,
            labels=labels,
            stamp_ns=frame_set.stamp_ns,
            sequence=frame_set.sequence,
            frame_id=frame_set.frame_id,
            missing_cameras=frame_set.missing_cameras,
            timings={"encode": encoded - start, "render": rendered - encoded, "postprocess": done - rendered},
        )

    def _validate(self, frame_set: FrameSet) -> None:
        validate_frame_set(frame_set, self.max_views)
        if self.rig is not None:
            unknown = [name for name in frame_set.frames if name not in self.rig.camera_names]
            if unknown:
                raise PerceptionInputError(
                    f"frame set {frame_set.sequence}: camera(s) {unknown} are not in rig {self.rig.name!r} "
                    f"(it has {list(self.rig.camera_names)})"
                )

    def _warm_start_slots(self) -> torch.Tensor | None:
        return self._previous_slots if self.config.warm_start else None

    def _source_views(self, views: list[PreparedView], frame_set: FrameSet) -> SourceViews:
        """[1, V, ...] model input; poses (and depth, for encoders that read it) in model units."""
        images = np.stack([view.image for view in views]).astype(np.float32) / 255.0
        intrinsics = np.stack([view.pinhole.K for view in views])
        poses = self.scene_box.pose_to_model(np.stack([view.pinhole.cam_to_world for view in views]))
        return SourceViews(
            images=batch_tensor(images, self._device).permute(0, 1, 4, 2, 3),
            intrinsics=batch_tensor(intrinsics, self._device),
            cam_to_world=batch_tensor(poses, self._device),
            view_mask=torch.ones(1, len(views), dtype=torch.bool, device=self._device),
            depth=self._model_depth(views, frame_set) if self.model.config.reads_measured_depth else None,
        )

    def _model_depth(self, views: list[PreparedView], frame_set: FrameSet) -> torch.Tensor | None:
        """[1, V, H, W] each camera's measured z-depth at the model's input size, model units, NaN
        for cameras without depth; None when no camera sent depth or `use_measured_depth` is off."""
        measured = {view.name: frame_set.frames[view.name].depth for view in views}
        if not self.config.use_measured_depth or all(depth is None for depth in measured.values()):
            return None
        empty = np.full(views[0].image.shape[:2], np.nan, np.float32)
        depths = [empty if measured[view.name] is None else pinhole_depth(view, measured[view.name]) for view in views]
        return batch_tensor(self.scene_box.distance_to_model(np.stack(depths)), self._device)

    def _render(self, encoding, cameras) -> list[ViewRender]:
        interval, chunk = self._ray_interval(), self.config.chunk_size
        if self._fine_model is None:
            return render_views(self.model, encoding, cameras, self.scene_box, interval, chunk)
        sampling = self.config.surface_sampling
        return render_views_surface_guided(self.model, self._fine_model, encoding, cameras, self.scene_box, interval, chunk, sampling)

    def _ray_interval(self) -> RayInterval:
        box = 1.0 + self.config.box_margin if self.config.clip_rays_to_box else None
        return RayInterval(self.preset.data.near, self.preset.data.far, box)

    def _postprocess(
        self, views: list[PreparedView], renders: list[ViewRender], frame_set: FrameSet
    ) -> tuple[tuple[ObjectResult, ...], ObjectResult | None, dict[str, np.ndarray]]:
        evidence = [_SlotEvidence.of(view, render, self._measured(view, frame_set), self.config) for view, render in zip(views, renders)]
        table = self._table_plane(evidence)
        if table is not None:
            evidence = [e.without_table(table, self.config.cloud.plane_distance) for e in evidence]
        segments = self._segments(evidence, table)
        clouds = [clean_cloud(segment.cloud, self.config.cloud) for segment in segments]
        kept = [index for index, cloud in enumerate(clouds) if len(cloud)]
        track_ids = self.tracker.update([Detection(clouds[index].points) for index in kept], frame_set.sequence, frame_set.stamp_ns)
        objects = tuple(
            object_result(track_id, segments[index].slot, clouds[index], segments[index].masks, segments[index].confidence)
            for track_id, index in zip(track_ids, kept)
        )
        labels = label_images({e.name: e.native_labels.shape for e in evidence}, objects)
        return objects, self._background(evidence, labels), labels

    def _segments(self, evidence: list["_SlotEvidence"], table: np.ndarray | None) -> list[Segment]:
        """Objects from the slots that cover `min_pixels`: with measured geometry where every
        camera has depth and the table was found (`depth_segments`), else one per slot."""
        num_slots = evidence[0].label_probs.shape[-1]
        pixel_counts = sum(np.bincount(e.render_labels.ravel(), minlength=num_slots) for e in evidence)
        eligible = pixel_counts >= self.config.min_pixels
        if self.config.depth_segments and table is not None and all(e.measured is not None for e in evidence):
            views = [MeasuredSlots(e.name, e.measured, e.measured_probs * eligible, e.native_labels.shape) for e in evidence]
            return depth_segments(views, table, self.scene_box, self.config.cloud.voxel_size, self.config.segments)
        return [
            Segment(slot, _slot_cloud(slot, evidence), _native_masks(slot, evidence), _slot_confidence(slot, evidence))
            for slot in map(int, np.flatnonzero(eligible[1:]) + 1)
        ]

    def _depth(self, view: PreparedView, frame_set: FrameSet) -> np.ndarray | None:
        """The view's depth image, None without one (or with `use_measured_depth` off)."""
        return frame_set.frames[view.name].depth if self.config.use_measured_depth else None

    def _measured_distance(self, view: PreparedView, frame_set: FrameSet, camera: Camera) -> np.ndarray | None:
        """(h, w) metres along `camera`'s (the view's render camera) rays to the surface its depth
        image measured, NaN = none; None without depth."""
        depth = self._depth(view, frame_set)
        return None if depth is None else measured_ray_distance(view, depth, camera)

    def _measured(self, view: PreparedView, frame_set: FrameSet) -> MeasuredDepth | None:
        depth = self._depth(view, frame_set)
        return None if depth is None else measure(view, depth)

    def _table_plane(self, evidence: list["_SlotEvidence"]) -> np.ndarray | None:
        """(4,) the plane of the background's measured points, None without measured depth or a plane."""
        measured = [e.cloud(0).points for e in evidence if e.measured is not None]
        if not measured or sum(map(len, measured)) < 3:
            return None
        voxels, _ = voxel_groups(np.concatenate(measured), self.config.cloud.voxel_size)  # RANSAC needs no outlier removal
        fit = fit_plane(voxels, self.config.cloud)
        return fit.plane if fit.inlier_ratio >= self.config.plane_inlier_ratio else None

    def _background(self, evidence: list["_SlotEvidence"], labels: dict[str, np.ndarray]) -> ObjectResult | None:
        """Slot 0 is the table by the locality constraint; publish it only if it is a plane. Its
        masks: every pixel no object holds (labels: camera -> (H, W) track ids)."""
        cloud = clean_cloud(_slot_cloud(0, evidence), self.config.cloud)
        if len(cloud) < 3 or fit_plane(cloud.points, self.config.cloud).inlier_ratio < self.config.plane_inlier_ratio:
            return None
        masks = {name: image == 0 for name, image in labels.items()}
        return object_result(0, 0, cloud, masks, _slot_confidence(0, evidence))


def _fine_pass_model(model, sampling: SurfaceSampling | None):
    """The network of the second pass: None for one pass, the model itself for whole rays,
    else the same weights sampling `fine_points` per ray."""
    if sampling is None:
        return None
    return model if sampling.fine_points is None else model.with_points_per_ray(sampling.fine_points)


@dataclass(frozen=True, eq=False)
class _SlotEvidence:
    """One camera's evidence, prepared once and shared by every slot.

    render_labels: (h, w) argmax slot; label_probs: (h, w, K); native_labels: (H, W) argmax slot
    at the camera's native resolution; cloud_points: the points this camera gives the clouds;
    measured: its back-projected depth image, if it has one and the config uses it.
    """

    name: str
    render_labels: np.ndarray
    label_probs: np.ndarray
    native_labels: np.ndarray
    cloud_points: "_LabelledPoints"
    measured: MeasuredDepth | None
    measured_probs: np.ndarray | None

    @staticmethod
    def of(view: PreparedView, render: ViewRender, measured: MeasuredDepth | None, config: PerceptionConfig) -> "_SlotEvidence":
        probs = label_probabilities(render)
        native_probs = native_label_probabilities(probs, render.camera, view.native)
        depth_probs = None
        if measured is None:
            cloud_points = _rendered_points(view, render, probs, config)
        else:
            same_size = (measured.camera.height, measured.camera.width) == native_probs.shape[:2]
            depth_probs = native_probs if same_size else native_label_probabilities(probs, render.camera, measured.camera)
            depth_probs = depth_probs.reshape(-1, probs.shape[-1])
            cloud_points = _measured_points(measured, depth_probs, config)
        if config.mask_refinement is not None:
            native_probs = _refined(native_probs, view.native_image, config.mask_refinement)
        return _SlotEvidence(view.name, probs.argmax(axis=-1), probs, native_probs.argmax(axis=-1), cloud_points, measured, depth_probs)

    def cloud(self, slot: int) -> Cloud:
        return self.cloud_points.cloud.select(self.cloud_points.labels == slot)

    def without_table(self, plane: np.ndarray, distance: float) -> "_SlotEvidence":
        """Measured pixels on the table plane (4,) relabelled background, in the masks and the clouds."""
        if self.measured is None:
            return self
        on_table = nearest_resized(self.measured.on_plane(plane, distance), *self.native_labels.shape)
        cloud = self.cloud_points.cloud
        cloud_on_table = np.abs(cloud.points @ plane[:3] + plane[3]) < distance
        return dataclasses.replace(
            self,
            native_labels=np.where(on_table, 0, self.native_labels),
            cloud_points=_LabelledPoints(cloud, np.where(cloud_on_table, 0, self.cloud_points.labels)),
        )


@dataclass(frozen=True, eq=False)
class _LabelledPoints:
    """Cloud points of one camera that passed the thresholds, each with its slot: labels (M,)."""

    cloud: Cloud
    labels: np.ndarray


def _rendered_points(view: PreparedView, render: ViewRender, probs: np.ndarray, config: PerceptionConfig) -> _LabelledPoints:
    """Render pixels back-projected along their rays to the rendered surface.

    probs (h, w, K): `label_probabilities(render)`; a pixel counts if its opacity and its own
    slot's probability pass the thresholds; its confidence is opacity x slot probability.
    """
    camera = render.camera
    labels = probs.argmax(axis=-1).ravel()
    slot_prob = _at_labels(render.slot_probs, labels)
    keep = ((render.opacity >= config.opacity_threshold) & np.isfinite(render.distance)).ravel() & (slot_prob >= config.slot_prob_threshold)
    points = points_along_rays(camera, np.nan_to_num(render.distance))[keep]
    colors = cv2.resize(view.image, (camera.width, camera.height), interpolation=cv2.INTER_AREA).reshape(-1, 3)[keep]
    confidence = (render.opacity.ravel() * slot_prob)[keep].astype(np.float32)
    return _LabelledPoints(Cloud(points, colors, confidence), labels[keep])


def _measured_points(measured: MeasuredDepth, probs: np.ndarray, config: PerceptionConfig) -> _LabelledPoints:
    """Measured pixels labelled by the label probabilities probs (h', w', K) at the depth image's
    pixels; one counts if its label's probability passes `slot_prob_threshold`, which is also its
    confidence."""
    labels = probs.argmax(axis=-1).ravel()
    label_prob = _at_labels(probs, labels)
    keep = measured.valid & (label_prob >= config.slot_prob_threshold)
    cloud = Cloud(measured.points[keep], measured.colors[keep], label_prob[keep].astype(np.float32))
    return _LabelledPoints(cloud, labels[keep])


def _refined(probs: np.ndarray, image: np.ndarray, refinement: MaskRefinement) -> np.ndarray:
    """(H, W, K) label probabilities refined with the (H, W, 3) uint8 camera image of the same pixels."""
    rgb = torch.from_numpy(image.astype(np.float32) / 255.0).permute(2, 0, 1)[None]
    refined = refine_probabilities(torch.from_numpy(np.ascontiguousarray(probs, dtype=np.float32)).permute(2, 0, 1)[None], rgb, refinement)
    return refined[0].permute(1, 2, 0).numpy()


def _at_labels(values: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """values (..., K) per pixel and slot, labels (N,) flat -> (N,) each pixel's value for its label."""
    return np.take_along_axis(values.reshape(len(labels), -1), labels[:, None], axis=1)[:, 0]


def _slot_cloud(slot: int, evidence: list[_SlotEvidence]) -> Cloud:
    """The raw cloud of one slot fused over all cameras."""
    return Cloud.concatenate([e.cloud(slot) for e in evidence])


def _native_masks(slot: int, evidence: list[_SlotEvidence]) -> dict[str, np.ndarray]:
    return {e.name: e.native_labels == slot for e in evidence}


def _slot_confidence(slot: int, evidence: list[_SlotEvidence]) -> float:
    """Mean label probability over the slot's render pixels in all cameras."""
    values = np.concatenate([e.label_probs[..., slot][e.render_labels == slot] for e in evidence])
    return float(values.mean()) if values.size else 0.0
