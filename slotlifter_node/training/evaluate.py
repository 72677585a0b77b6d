"""Evaluation as the paper reports it: render every pixel of held-out views and score them.

Input (source) views give ARI, FG-ARI and mIoU of the segmentation; novel views give PSNR and
SSIM of the colours and NV-ARI, NV-FG-ARI and NV-mIoU. The predicted segment of a pixel is its
argmax slot; scores are per image, averaged per scene, then over scenes. The trainer's
validation uses the same code on a few val scenes. With a `MaskRefinement`, the source views are
also scored after snapping their slot probabilities to the camera image's edges (the refined_*
metrics); novel views have no camera image, so theirs (refined_nv_*) multiply their own
probabilities by the refined ones of the source views that see their surface (the one the rig's
measured depth puts along their rays, where it has depth; otherwise the rendered one). With
`SurfaceMasks`, every view's slot probabilities are read on a short segment around its measured
surface (`perception.surface_masks`) instead of along the whole ray, before any refinement; colour
and depth stay those of the whole rays.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch import Tensor
from tqdm import tqdm

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.data.datasets import FullScene, FullView, SceneRayDataset, SceneSource, open_scenes
from slotlifter_node.data.format import SceneMeta, ViewImages, read_dataset_index
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.rig import Rig, load_rig
from slotlifter_node.model.measured_depth import SurfaceSearch, measured_surface_distance
from slotlifter_node.perception.mask_refinement import (
    MaskRefinement,
    fuse_probabilities,
    probabilities_seen_from_sources,
    probabilities_seen_on_measured_surfaces,
    refine_probabilities,
)
from slotlifter_node.perception.surface_masks import SurfaceMasks, SurfaceRenderer
from slotlifter_node.training import metrics
from slotlifter_node.training.checkpoint import load_checkpoint
from slotlifter_node.training.visualize import colour_labels, panel, save_png
from slotlifter_node.types import SceneEncoding, SourceViews


@dataclass(frozen=True, eq=False)
class ViewPrediction:
    """What the model rendered for one full view: rgb (H, W, 3) in [0, 1] (None when rendered
    without colour), depth (H, W) distance along each ray, model units, slot_probs [K, H, W];
    refined_probs [K, H, W] the same after refinement (with the view's camera image, or a novel
    view's from the source views; None when not refined)."""

    rgb: np.ndarray | None
    depth: np.ndarray
    slot_probs: Tensor
    refined_probs: Tensor | None = None

    @property
    def segmentation(self) -> np.ndarray:
        """(H, W) int argmax slot (0 = the background slot)."""
        return self.slot_probs.argmax(dim=0).numpy()

    @property
    def refined_segmentation(self) -> np.ndarray | None:
        return None if self.refined_probs is None else self.refined_probs.argmax(dim=0).numpy()


@dataclass(frozen=True)
class SceneScores:
    """Per-view scores of one scene (None where a view has nothing to score, e.g. FG-ARI of a
    view showing no object). psnr to nv_miou are on novel views, ari to refined_miou on source
    views, refined_nv_* on novel views again; the depth errors (model units, `metrics.depth_error`)
    on every pixel with a surface and on the objects' pixels, of the source and the novel views."""

    scene_id: str
    psnr: tuple[float, ...]
    ssim: tuple[float, ...]
    nv_ari: tuple[float | None, ...]
    nv_fg_ari: tuple[float | None, ...]
    nv_miou: tuple[float | None, ...]
    ari: tuple[float | None, ...]
    fg_ari: tuple[float | None, ...]
    miou: tuple[float | None, ...]
    refined_ari: tuple[float | None, ...] = ()
    refined_fg_ari: tuple[float | None, ...] = ()
    refined_miou: tuple[float | None, ...] = ()
    refined_nv_ari: tuple[float | None, ...] = ()
    refined_nv_fg_ari: tuple[float | None, ...] = ()
    refined_nv_miou: tuple[float | None, ...] = ()
    depth_error: tuple[float | None, ...] = ()
    object_depth_error: tuple[float | None, ...] = ()
    nv_depth_error: tuple[float | None, ...] = ()
    nv_object_depth_error: tuple[float | None, ...] = ()


@dataclass(frozen=True)
class MetricSummary:
    """Every metric averaged per scene, then over scenes; None when no view could be scored."""

    psnr: float | None
    ssim: float | None
    nv_ari: float | None
    nv_fg_ari: float | None
    nv_miou: float | None
    ari: float | None
    fg_ari: float | None
    miou: float | None
    refined_ari: float | None = None
    refined_fg_ari: float | None = None
    refined_miou: float | None = None
    refined_nv_ari: float | None = None
    refined_nv_fg_ari: float | None = None
    refined_nv_miou: float | None = None
    depth_error: float | None = None
    object_depth_error: float | None = None
    nv_depth_error: float | None = None
    nv_object_depth_error: float | None = None


@torch.no_grad()
def render_view(
    model, encoding: SceneEncoding, view: FullView, near: float, far: float, chunk_size: int, refinement: MaskRefinement | None = None,
    with_colour: bool = True,
) -> ViewPrediction:
    """Render every pixel of `view` from a batch-of-one encoding (model in eval mode); with
    `refinement`, also refine its slot probabilities with the view's ground-truth image (the
    camera image, for a source view). with_colour False: no rgb (masks need none), faster."""
    rays = view.target.rays(near, far).to(encoding.slots.device)
    output = model.render_rays(encoding, rays, chunk_size=chunk_size, with_colour=with_colour)
    shape = (view.height, view.width)
    prediction = ViewPrediction(
        rgb=None if output.rgb is None else output.rgb[0].float().cpu().numpy().reshape(*shape, 3),
        depth=output.depth[0].float().cpu().numpy().reshape(shape),
        slot_probs=output.slot_probs[0].float().reshape(*shape, -1).permute(2, 0, 1).cpu(),  # [K, H, W]
    )
    return prediction if refinement is None else refined_with_image(view, prediction, refinement)


def refined_with_image(view: FullView, prediction: ViewPrediction, refinement: MaskRefinement) -> ViewPrediction:
    """`prediction` of a view a camera took, with its slot probabilities refined with that camera's image."""
    image = view.target.rgb.reshape(view.height, view.width, 3).permute(2, 0, 1)[None]
    return replace(prediction, refined_probs=refine_probabilities(prediction.slot_probs[None], image, refinement)[0])


def measured_distance(view: FullView, prediction: ViewPrediction, source: SourceViews, search: SurfaceSearch) -> tuple[Tensor, Tensor]:
    """Distance [H*W] along `view`'s rays to the measured surface (model units) and found [H*W]
    bool: a source view's own depth image; for a novel view, the surface the depth images of
    `source` (the encoded views, batch of one) put along its rays (`measured_surface_distance`
    from its rendered depth, `prediction.depth`)."""
    if view.role == "source":
        return view.target.depth, view.target.depth.isfinite()
    rendered = torch.from_numpy(prediction.depth).reshape(1, -1)
    distance, found = measured_surface_distance(view.target.origins[None], view.target.directions[None], rendered, source, search)
    return distance[0], found[0]


def at_measured_surface(
    renderer: SurfaceRenderer, encoding: SceneEncoding, view: FullView, prediction: ViewPrediction, distance: Tensor, found: Tensor, chunk_size: int
) -> ViewPrediction:
    """`prediction` with the slot probabilities `renderer` reads on the measured surface [H*W]
    (`measured_distance`) where `found` [H*W], its own elsewhere."""
    own = prediction.slot_probs.flatten(1).T  # [H*W, K]
    probs = renderer.slot_probabilities(encoding, view.target.origins, view.target.directions, distance, found, own, chunk_size)
    return replace(prediction, slot_probs=probs.T.reshape(prediction.slot_probs.shape))


def refined_from_sources(
    view: FullView, prediction: ViewPrediction, source: SourceViews, sources: list[ViewPrediction], refinement: MaskRefinement,
    measured: tuple[Tensor, Tensor] | None = None,
) -> ViewPrediction:
    """`prediction` of a view no camera took, with refined_probs: its own probabilities times the
    refined ones of the `sources` (the renders of `source`'s views, in order) that see its surface:
    where the source views measured depth (and `refinement.measured_surfaces`), the surface those
    measurements put along its rays (`measured_surface_distance`; `measured`: the view's
    `measured_distance` with `refinement.surface_search`, if already found); otherwise the one it
    rendered."""
    shape = (view.height, view.width)
    origins, directions = view.target.origins[None], view.target.directions[None]  # [1, H*W, 3]
    probs = torch.stack([p.refined_probs for p in sources])[None]  # [1, V, K, H, W]
    if refinement.measured_surfaces and source.depth is not None:
        distance, found = measured if measured is not None else measured_distance(view, prediction, source, refinement.surface_search)
        seen, seen_mask = probabilities_seen_on_measured_surfaces(origins + directions * distance[None, :, None], source, probs, refinement.surface_tolerance)
        seen_mask = seen_mask & found
    else:
        rendered = torch.from_numpy(prediction.depth).reshape(1, -1)
        distances = torch.stack([torch.from_numpy(p.depth) for p in sources])[None]  # [1, V, H, W]
        seen, seen_mask = probabilities_seen_from_sources(origins + directions * rendered[..., None], source, probs, distances, refinement.source_tolerance)
    own = prediction.slot_probs.flatten(1).T  # [H*W, K]
    fused = fuse_probabilities(own, seen[0], seen_mask[0])
    return replace(prediction, refined_probs=fused.T.reshape(-1, *shape))


@torch.no_grad()
def score_scene(
    model,
    scene: FullScene,
    near: float,
    far: float,
    *,
    chunk_size: int = 4096,
    views_per_role: int | None = None,
    refinement: MaskRefinement | None = None,
    source_colour: bool = True,
    surface: SurfaceRenderer | None = None,
) -> tuple[SceneScores, list[tuple[FullView, ViewPrediction]]]:
    """Scores of one scene and the renders they came from.

    views_per_role: score only the first this many source and novel views (cheap validation).
    refinement: also score the refined segmentation of the source views (refined_*) and of the
        novel views, refined through the source views (refined_nv_*).
    source_colour: False renders the source views without colour (no score reads it; their
        `rgb` is None).
    surface: every view's slot probabilities are read on the measured surface (`SurfaceMasks`;
        the scene's source views need depth), before any refinement.
    """
    if refinement is not None and views_per_role is not None:
        raise ValueError("score_scene: refinement carries the source views' masks into the novel views, so it needs every source view (views_per_role None)")
    device = next(model.parameters()).device
    source = scene.source.batched()
    if surface is not None and source.depth is None:
        raise ValueError(f"score_scene: masks at the measured surface need the source views' depth; scene {scene.scene_id} has none")
    encoding = model.encode_scene(source.to(device))
    source_views = [view for view in scene.views if view.role == "source"][:views_per_role]
    novel_views = [view for view in scene.views if view.role == "novel"][:views_per_role]
    source_part = [(view, render_view(model, encoding, view, near, far, chunk_size, with_colour=source_colour)) for view in source_views]
    novel_part = [(view, render_view(model, encoding, view, near, far, chunk_size)) for view in novel_views]
    measured = {}  # view name -> its `measured_distance`, with surface.masks.search
    if surface is not None:
        # a novel view left on whole rays needs no search (refinement runs its own where it needs one)
        read_at_surface = source_part + (novel_part if surface.masks.novel_views else [])
        measured = {view.name: measured_distance(view, p, source, surface.masks.search) for view, p in read_at_surface}
        source_part = [(view, at_measured_surface(surface, encoding, view, p, *measured[view.name], chunk_size)) for view, p in source_part]
        if surface.masks.novel_views:
            novel_part = [(view, at_measured_surface(surface, encoding, view, p, *measured[view.name], chunk_size)) for view, p in novel_part]
        if refinement is not None and surface.masks.search != refinement.surface_search:
            measured = {}
    if refinement is not None:
        source_part = [(view, refined_with_image(view, p, refinement)) for view, p in source_part]
        # the encoded views, which may be fewer than the scored ones (single-view presets)
        by_name = {view.name: p for view, p in source_part}
        sources = [by_name[name] for name in scene.source.names]
        novel_part = [(v, refined_from_sources(v, p, source, sources, refinement, measured.get(v.name))) for v, p in novel_part]
    rendered = source_part + novel_part

    def gt_rgb(view: FullView) -> torch.Tensor:
        return view.target.rgb.reshape(view.height, view.width, 3)

    def segmentation_scores(part, segmentation_of: Callable[[ViewPrediction], np.ndarray]) -> tuple[tuple, tuple, tuple]:
        """ARI, FG-ARI and mIoU per view of `part` for the segmentation `segmentation_of` picks."""
        pairs = [(view.target.instance.numpy().reshape(view.height, view.width), segmentation_of(p)) for view, p in part]
        return (
            tuple(metrics.adjusted_rand_index(truth, labels) for truth, labels in pairs),
            tuple(metrics.foreground_ari(truth, labels) for truth, labels in pairs),
            tuple(metrics.matched_miou(truth, labels) for truth, labels in pairs),
        )

    def depth_scores(part, objects_only: bool) -> tuple:
        """`metrics.depth_error` per view of `part`, on every pixel with a surface or the objects' alone."""
        return tuple(
            metrics.depth_error(p.depth, view.target.depth.numpy().reshape(p.depth.shape),
                                view.target.instance.numpy().reshape(p.depth.shape) > 0 if objects_only else None)
            for view, p in part
        )

    nv_ari, nv_fg_ari, nv_miou = segmentation_scores(novel_part, lambda p: p.segmentation)
    ari, fg_ari, miou = segmentation_scores(source_part, lambda p: p.segmentation)
    refined = segmentation_scores(source_part, lambda p: p.refined_segmentation) if refinement is not None else ((), (), ())
    refined_nv = segmentation_scores(novel_part, lambda p: p.refined_segmentation) if refinement is not None else ((), (), ())
    scores = SceneScores(
        scene_id=scene.scene_id,
        psnr=tuple(metrics.psnr(torch.from_numpy(p.rgb), gt_rgb(v)) for v, p in novel_part),
        ssim=tuple(metrics.ssim(torch.from_numpy(p.rgb).permute(2, 0, 1), gt_rgb(v).permute(2, 0, 1)) for v, p in novel_part),
        nv_ari=nv_ari,
        nv_fg_ari=nv_fg_ari,
        nv_miou=nv_miou,
        ari=ari,
        fg_ari=fg_ari,
        miou=miou,
        refined_ari=refined[0],
        refined_fg_ari=refined[1],
        refined_miou=refined[2],
        refined_nv_ari=refined_nv[0],
        refined_nv_fg_ari=refined_nv[1],
        refined_nv_miou=refined_nv[2],
        depth_error=depth_scores(source_part, objects_only=False),
        object_depth_error=depth_scores(source_part, objects_only=True),
        nv_depth_error=depth_scores(novel_part, objects_only=False),
        nv_object_depth_error=depth_scores(novel_part, objects_only=True),
    )
    return scores, rendered


def summarise(scores: list[SceneScores]) -> MetricSummary:
    values = {f.name: metrics.scene_average([list(getattr(s, f.name)) for s in scores]) for f in fields(MetricSummary)}
    return MetricSummary(**values)


# ---------------------------------------------------------------- evaluating a checkpoint


class RigScenes:
    """Stored scenes seen through another rig (issue 9.3): each scene's source cameras are
    replaced by the rig's cameras (at the data set's image size), its novel cameras are kept,
    and every view is rendered afresh from the scene's stored objects by `render`.

    render: (scene meta, cameras) -> {camera name: ViewImages}; the simulator's `rerender`.
    """

    def __init__(self, base: SceneSource, rig: Rig, image_size: tuple[int, int], render: Callable) -> None:
        width, height = image_size
        self.base = base
        self.rig = rig
        self.cameras = tuple(camera.resized(width, height) for camera in rig.cameras)
        self.render = render
        self._cached: tuple[int, dict] | None = None

    def __len__(self) -> int:
        return len(self.base)

    def meta(self, index: int) -> SceneMeta:
        stored = self.base.meta(index)
        novel = stored.novel_cameras
        names = {camera.name for camera in self.cameras} & {camera.name for camera in novel}
        if names:
            raise ValueError(f"rig {self.rig.name!r}: camera names {sorted(names)} clash with the stored novel views")
        return replace(stored, cameras=self.cameras + novel, roles=("source",) * len(self.cameras) + ("novel",) * len(novel), scene_box=self.rig.scene_box)

    def view(self, index: int, camera: Camera) -> ViewImages:
        # one render call per scene: the renderer builds its scene once for all cameras
        if self._cached is None or self._cached[0] != index:
            meta = self.meta(index)
            self._cached = (index, self.render(self.base.meta(index), meta.cameras))
        return self._cached[1][camera.name]


@dataclass(frozen=True)
class EvalOptions:
    """The command line of `slotlifter eval`."""

    checkpoint: Path
    data: Path
    split: str = "test"
    rig: Path | None = None
    out: Path | None = None
    scenes: int | None = None
    """Evaluate only the first this many scenes of the split (None = all)."""
    device: str = "cpu"
    chunk_size: int = 4096
    refinement: MaskRefinement | None = None
    """Also score the source views' segmentation refined with their camera images."""
    points_per_ray: int | None = None
    """Render with this many samples per ray instead of the checkpoint's own (None = its own).
    A render setting like chunk_size: the same weights, sampled more densely along each ray."""
    surface_masks: SurfaceMasks | None = None
    """Read every view's slot probabilities on the measured surface (`perception.surface_masks`)."""
    source_colour: bool = True
    """Render the source views' colour, which only their panel rows show (False: faster, most with
    `decoder.separate_appearance`, whose second decoder then renders the novel views alone)."""
    resume: bool = False
    """Continue the report.json in `out` that an interrupted evaluation of the same checkpoint,
    data, split, rig, refinement and samples per ray left (it is rewritten after every scene)."""

    def __post_init__(self) -> None:
        if self.points_per_ray is not None and self.points_per_ray < 1:
            raise ValueError(f"EvalOptions.points_per_ray must be >= 1 (or None), got {self.points_per_ray}")
        if self.resume and self.out is None:
            raise ValueError("EvalOptions.resume needs `out`, the folder whose report.json it continues")


@dataclass(frozen=True)
class EvalReport:
    checkpoint: str
    preset: str
    step: int
    data: str
    split: str
    rig: str | None
    refinement: MaskRefinement | None
    points_per_ray: int
    summary: MetricSummary
    scenes: tuple[SceneScores, ...]
    surface_masks: SurfaceMasks | None = None


def evaluate(options: EvalOptions, render: Callable | None = None) -> EvalReport:
    """Score a checkpoint on a split; with `out`, write report.json and a PNG panel per scene.

    render: the re-renderer `RigScenes` needs when `options.rig` is set.
    """
    device = torch.device(options.device)
    if device.type == "cpu":
        configure_cpu_runtime()
    model, preset, state = load_checkpoint(options.checkpoint, map_location=device)
    model.eval()
    if options.points_per_ray is not None:
        model = model.with_points_per_ray(options.points_per_ray)
    dataset = _eval_dataset(options, preset, render)
    surface = None if options.surface_masks is None else SurfaceRenderer.of(model, preset.train, options.surface_masks)
    count = len(dataset) if options.scenes is None else min(options.scenes, len(dataset))

    def report_of(scores: list[SceneScores]) -> EvalReport:
        return EvalReport(
            checkpoint=str(options.checkpoint),
            preset=preset.name,
            step=state.step,
            data=str(options.data),
            split=options.split,
            rig=None if options.rig is None else str(options.rig),
            refinement=options.refinement,
            points_per_ray=model.config.num_points,
            summary=summarise(scores),
            scenes=tuple(scores),
            surface_masks=options.surface_masks,
        )

    scores = _resumed_scores(options, report_of([]), dataset) if options.resume else []
    for index in tqdm(range(len(scores), count), desc=f"eval {options.split}", unit="scene", total=count, initial=min(len(scores), count)):
        scene_scores, rendered = score_scene(
            model, dataset.full_scene(index), dataset.near, dataset.far, chunk_size=options.chunk_size, refinement=options.refinement,
            source_colour=options.source_colour, surface=surface,
        )
        scores.append(scene_scores)
        if options.out is not None:
            save_png(options.out / "panels" / f"{scene_scores.scene_id}.png", _scene_panel(rendered, dataset.near, dataset.far))
            # after every scene, so a stopped evaluation loses at most one scene (`resume`)
            (options.out / "report.json").write_text(json.dumps(asdict(report_of(scores)), indent=2))
    report = report_of(scores[:count])
    if options.out is not None:
        (options.out / "report.json").write_text(json.dumps(asdict(report), indent=2))
    return report


_RESUME_KEYS = ("checkpoint", "preset", "step", "data", "split", "rig", "refinement", "points_per_ray", "surface_masks")


def _resumed_scores(options: EvalOptions, fresh: EvalReport, dataset: SceneRayDataset) -> list[SceneScores]:
    """The scene scores of the report.json in `options.out` (none if there is none), after checking
    that it scored what this evaluation scores, scene by scene."""
    path = options.out / "report.json"
    if not path.is_file():
        return []
    stored = json.loads(path.read_text())
    expected = asdict(fresh)
    differing = [key for key in _RESUME_KEYS if stored.get(key) != expected[key]]
    if differing:
        details = ", ".join(f"{key}: {stored.get(key)!r} there, {expected[key]!r} now" for key in differing)
        raise ValueError(f"--resume: {path} is the report of another evaluation ({details}); use another --out")
    scores = [SceneScores(**{key: value if key == "scene_id" else tuple(value) for key, value in scene.items()}) for scene in stored["scenes"]]
    for index, scene in enumerate(scores[: len(dataset)]):
        if dataset.scenes.meta(index).scene_id != scene.scene_id:
            raise ValueError(f"--resume: {path} scored scene {scene.scene_id} at position {index}, where the split now has "
                             f"{dataset.scenes.meta(index).scene_id}; use another --out")
    return scores


def _eval_dataset(options: EvalOptions, preset, render: Callable | None) -> SceneRayDataset:
    scenes = open_scenes(options.data, options.split, num_source_views=preset.data.num_source_views)
    if options.rig is not None:
        if render is None:
            raise ValueError("evaluating through another rig needs a renderer (the simulator's rerender)")
        scenes = RigScenes(scenes, load_rig(options.rig), read_dataset_index(options.data).image_size, render)
    single_view = preset.model.lifting.view_aggregation == "single"
    return SceneRayDataset(scenes, preset.data, ray_batch=1, max_source_views=1 if single_view else None)


def _scene_panel(rendered: list[tuple[FullView, ViewPrediction]], near: float, far: float) -> np.ndarray:
    """One panel row per view (source views first), stacked; with refinement a fifth column shows
    the refined segmentation. A view rendered without colour shows black for its render."""

    def view_row(view: FullView, p: ViewPrediction) -> np.ndarray:
        truth = view.target.rgb.numpy().reshape(view.height, view.width, 3)
        return panel(truth, np.zeros_like(truth) if p.rgb is None else p.rgb, p.depth, p.segmentation, near, far)

    rows = [view_row(view, p) for view, p in rendered]
    if all(p.refined_probs is not None for _, p in rendered):
        rows = [np.concatenate([row, colour_labels(p.refined_segmentation)], axis=1) for row, (_, p) in zip(rows, rendered)]
    return np.concatenate(rows, axis=0)
