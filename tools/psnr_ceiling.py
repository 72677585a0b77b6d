"""How much novel-view PSNR the data allows, and where a model loses it.

    python tools/psnr_ceiling.py --data data/tabletop-64 --split val --scenes 10 [--checkpoint C]

The ceiling: every novel-view pixel is re-projected through its ground-truth depth into the
source views, and its colour is the mean of the source pixels that see the same surface point
(their own depth agrees). That is what a renderer that reads colour from the source views at a
perfect surface could reach at best: view-dependent shading (speculars) and surfaces no source
view sees stay wrong. Pixels with no surface (the backdrop past the table) get the mean colour of
the source pixels with none; other pixels no source view sees get the mean colour of the seen ones.

With --checkpoint the model's novel views are rendered too, and its squared error is split by
region: object pixels, table pixels some source sees, table pixels no source sees, and the
backdrop (pixels with no surface). Averages are per image, then per scene, then over scenes, as `slotlifter eval` does.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.data.format import (
    SceneMeta,
    ViewImages,
    read_dataset_index,
    read_scene_meta,
    read_view,
    scene_dir,
)
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.perception.clouds import points_along_rays, points_from_z_depth
from slotlifter_node.training.metrics import paired_difference, psnr


@dataclass(frozen=True)
class ViewCeiling:
    """One novel view: the ceiling's PSNR, and masks (H, W) of its regions."""

    psnr: float
    psnr_seen: float
    regions: dict[str, np.ndarray]
    estimate: np.ndarray  # (H, W, 3) the re-projected colours


def surface_points(camera: Camera, depth: np.ndarray) -> np.ndarray:
    """(H, W) z-depth in metres (NaN = no surface) -> (H*W, 3) world points (NaN where none)."""
    points, valid = points_from_z_depth(camera, depth)
    return np.where(valid[:, None], points, np.nan)


def reprojected_colours(points: np.ndarray, camera: Camera, view: ViewImages, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Colours (N, 3) in [0, 1] that `camera` sees at world `points` (N, 3), and whether it sees
    each point (N,): in the image, in front, and its own depth there within `tolerance` (relative)."""
    pixels, z = camera.project(np.nan_to_num(points, nan=0.0))
    map_x, map_y = (pixels[:, 0] - 0.5).astype(np.float32), (pixels[:, 1] - 0.5).astype(np.float32)
    colours = cv2.remap(view.rgb.astype(np.float32) / 255.0, map_x[None], map_y[None], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)[0]
    seen_depth = cv2.remap(np.nan_to_num(view.depth, nan=0.0), map_x[None], map_y[None], cv2.INTER_NEAREST)[0]
    inside = (map_x >= -0.5) & (map_x <= camera.width - 0.5) & (map_y >= -0.5) & (map_y <= camera.height - 0.5)
    visible = inside & np.isfinite(points).all(axis=1) & (z > 0) & (np.abs(seen_depth - z) <= tolerance * z)
    return colours, visible


def view_ceiling(
    sources: list[tuple[Camera, ViewImages]], camera: Camera, view: ViewImages, tolerance: float, points: np.ndarray | None = None
) -> ViewCeiling:
    """points: (H*W, 3) world surface points to re-project instead of the view's own depth's."""
    points = surface_points(camera, view.depth) if points is None else points
    total, count = np.zeros((len(points), 3)), np.zeros(len(points))
    for source_camera, source_view in sources:
        colours, visible = reprojected_colours(points, source_camera, source_view, tolerance)
        total[visible] += colours[visible]
        count[visible] += 1
    seen = count > 0
    estimate = np.where(seen[:, None], total / np.maximum(count, 1)[:, None], (total[seen].sum(0) / count[seen].sum()) if seen.any() else 0.5)
    backdrop = np.concatenate([source_view.rgb[np.isnan(source_view.depth)] for _, source_view in sources]) / 255.0
    if len(backdrop):  # what lies past every surface looks like what the sources show past theirs
        estimate[~np.isfinite(points).all(axis=1)] = backdrop.mean(axis=0)
    target = view.rgb.reshape(-1, 3).astype(np.float64) / 255.0
    shape = view.depth.shape
    is_object = view.instance.reshape(-1) > 0
    no_surface = np.isnan(view.depth).reshape(-1)  # the view's own depth, whatever `points` were
    regions = {"object": is_object, "seen_table": seen & ~is_object, "unseen_table": ~seen & ~is_object & ~no_surface, "backdrop": no_surface}
    return ViewCeiling(
        psnr=psnr(torch.from_numpy(estimate), torch.from_numpy(target)),
        psnr_seen=psnr(torch.from_numpy(estimate[seen]), torch.from_numpy(target[seen])),
        regions={name: mask.reshape(shape) for name, mask in regions.items()},
        estimate=estimate.reshape(*shape, 3),
    )


class ModelRenderer:
    """Renders a checkpoint's novel views of a split: by camera name, rgb (H, W, 3) in [0, 1] and
    the rendered surface points (H*W, 3) in world metres."""

    def __init__(self, checkpoint: Path, data: Path, split: str) -> None:
        from slotlifter_node.data.datasets import SceneRayDataset, open_scenes
        from slotlifter_node.training.checkpoint import load_checkpoint

        configure_cpu_runtime()
        self.model, preset, _ = load_checkpoint(checkpoint, map_location="cpu")
        self.model.eval()
        self.dataset = SceneRayDataset(open_scenes(data, split, num_source_views=preset.data.num_source_views), preset.data, ray_batch=1)

    def novel_views(self, index: int, meta: SceneMeta) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        from slotlifter_node.training.evaluate import render_view

        scene = self.dataset.full_scene(index)
        encoding = self.model.encode_scene(scene.source.batched())
        cameras = {c.name: c for c in meta.cameras}
        rendered = {}
        for view in (v for v in scene.views if v.role == "novel"):
            prediction = render_view(self.model, encoding, view, self.dataset.near, self.dataset.far, 4096)
            distance = meta.scene_box.distance_to_world(prediction.depth)
            rendered[view.name] = (prediction.rgb, points_along_rays(cameras[view.name], distance))
        return rendered


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--split", default="val")
    parser.add_argument("--scenes", type=int, default=10)
    parser.add_argument("--start", type=int, default=0, help="first scene index of the split")
    parser.add_argument("--tolerance", type=float, default=0.02, help="relative depth agreement that counts as the same surface")
    parser.add_argument("--checkpoint", type=Path, help="also split this model's novel-view error by region")
    args = parser.parse_args()

    scene_ids = read_dataset_index(args.data).splits[args.split][args.start : args.start + args.scenes]
    renderer = None if args.checkpoint is None else ModelRenderer(args.checkpoint, args.data, args.split)
    rows = []
    for offset, scene_id in enumerate(scene_ids):
        meta = read_scene_meta(scene_dir(args.data, scene_id))
        rendered = renderer.novel_views(args.start + offset, meta) if renderer else {}
        rows.append(scene_row(args.data, scene_id, meta, rendered, args.tolerance))
        print(f"{scene_id}: " + ", ".join(f"{k} {v:.3f}" for k, v in rows[-1].items()), flush=True)
    print(f"\nmean over {len(rows)} {args.split} scenes (per image, then per scene):")
    for key in rows[0]:
        print(f"| {key} | {np.nanmean([row[key] for row in rows]):.3f} |")


def scene_row(data: Path, scene_id: str, meta: SceneMeta, rendered: dict[str, tuple[np.ndarray, np.ndarray]], tolerance: float) -> dict[str, float]:
    """One scene's ceiling and, for the novel views in `rendered` (as `ModelRenderer.novel_views`), the model's
    PSNR in all and by region: each a mean over the scene's novel views (NaN-skipping: a view may lack a region)."""
    views = {c.name: (c, read_view(scene_dir(data, scene_id), c)) for c in meta.cameras}
    sources = [views[c.name] for c in meta.source_cameras]
    per_view = []
    for camera, role in zip(meta.cameras, meta.roles):
        if role != "novel":
            continue
        ceiling = view_ceiling(sources, *views[camera.name], tolerance)
        row = _view_row(ceiling, views[camera.name][1], rendered.get(camera.name, (None,))[0])
        if camera.name in rendered:
            # the same re-projection through the model's own depth: its geometry, perfect colour blending
            row["reprojected_model_depth_psnr"] = view_ceiling(sources, *views[camera.name], tolerance, rendered[camera.name][1]).psnr
        per_view.append(row)
    return {key: float(np.nanmean([row[key] for row in per_view])) for key in per_view[0]}


TRIAL_COLUMNS = ("model_psnr", "model_psnr_on_object", "model_psnr_on_seen_table", "model_psnr_on_unseen_table", "model_psnr_on_backdrop")
"""What the model card's trials (one file's variants rendered scene by scene) keep of `scene_row`."""


def add_trial_row(scores: dict[str, list[float]], data: Path, scene_id: str, meta: SceneMeta, renderer: "ModelRenderer", index: int) -> None:
    """Renders scene `index` of the renderer's split as its model stands and appends its `TRIAL_COLUMNS` to `scores`."""
    with torch.no_grad():
        row = scene_row(data, scene_id, meta, renderer.novel_views(index, meta), 0.02)
    for column in TRIAL_COLUMNS:
        scores[column].append(row[column])


def print_trial_means(scores: dict[str, dict[str, list[float]]], start: int, stop: int) -> None:
    """Each variant's means over val scenes start..stop-1 ({variant: {column: per-scene values}}), paired per scene
    against the variant "as shipped" where there is one."""
    print(f"mean over val scenes {start}-{stop - 1} (per image, then per scene; regions NaN-skipping):")
    base = dict(enumerate(scores["as shipped"]["model_psnr"])) if "as shipped" in scores else None
    for name, values in scores.items():
        line = f"{name}: " + ", ".join(f"{c.removeprefix('model_psnr_on_') if c != 'model_psnr' else 'all'} {np.nanmean(values[c]):.3f}" for c in TRIAL_COLUMNS)
        if base is not None:
            scenes, _, _, diff, error, higher = paired_difference(base, dict(enumerate(values["model_psnr"])))
            line += f"; all minus as shipped {diff:+.3f} (se {error:.3f}, {higher} of {scenes} higher)"
        print(line)


def run_trial(name: str, checkpoint: Path, start: int, stop: int, data: Path = Path("data/tabletop-64")) -> None:
    """Renders val scenes start..stop-1 as the code stands (a trial script patches it first) and prints a line
    "SCENE NAME:PSNR" per scene, as session55/paired_psnr.py reads them, then the means by region."""
    renderer = ModelRenderer(checkpoint, data, "val")
    ids = read_dataset_index(data).splits["val"]
    scores = {name: {column: [] for column in TRIAL_COLUMNS}}
    for index in range(start, stop):
        add_trial_row(scores[name], data, ids[index], read_scene_meta(scene_dir(data, ids[index])), renderer, index)
        print(f"{ids[index]} {name}:{scores[name]['model_psnr'][-1]:.3f}", flush=True)
    print_trial_means(scores, start, stop)


def _view_row(ceiling: ViewCeiling, view: ViewImages, rendered: np.ndarray | None) -> dict[str, float]:
    row = {"ceiling_psnr": ceiling.psnr, "ceiling_psnr_seen": ceiling.psnr_seen}
    row |= {f"share_px_{name}": float(mask.mean()) for name, mask in ceiling.regions.items()}
    # per-region PSNR says which region's gap to the ceiling is widest (NaN where a view has none of it)
    row |= {f"ceiling_psnr_on_{name}": _region_psnr(ceiling.estimate, view, mask) for name, mask in ceiling.regions.items()}
    if rendered is not None:
        squared = ((rendered.astype(np.float64) - view.rgb.astype(np.float64) / 255.0) ** 2).sum(axis=-1)
        row["model_psnr"] = psnr(torch.from_numpy(rendered), torch.from_numpy(view.rgb / 255.0))
        for name, mask in ceiling.regions.items():
            row[f"model_psnr_on_{name}"] = _region_psnr(rendered, view, mask)
            row[f"share_error_{name}"] = float(squared[mask].sum() / squared.sum())
            # PSNR if this region were rendered perfectly: what fixing it alone would buy
            row[f"model_psnr_if_{name}_perfect"] = -10.0 * math.log10(max(squared[~mask].sum(), 1e-12) / (3 * squared.size))
    return row


def _region_psnr(image: np.ndarray, view: ViewImages, mask: np.ndarray) -> float:
    """PSNR of image (H, W, 3) in [0, 1] against the view's RGB on the pixels of mask (H, W)."""
    if not mask.any():
        return float("nan")
    return psnr(torch.from_numpy(image[mask].astype(np.float64)), torch.from_numpy(view.rgb[mask] / 255.0))


if __name__ == "__main__":
    main()
