"""A PNG montage of one scene: per camera a row of rgb | depth | instance ids."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from slotlifter_node.data.format import ViewImages, read_dataset_index, read_scene, scene_dir
from slotlifter_node.geometry.rig import load_rig
from slotlifter_sim.renderer import render_views
from slotlifter_sim.scenes import make_scene

# instance id -> colour; 0 (table/background) stays black
PALETTE = np.array([[0, 0, 0], [230, 25, 75], [60, 180, 75], [255, 225, 25], [0, 130, 200], [245, 130, 48], [145, 30, 180], [70, 240, 240], [240, 50, 230], [210, 245, 60], [250, 190, 212]], np.uint8)


def montage(views: dict[str, ViewImages]) -> np.ndarray:
    """(rows * H, 3 * W, 3) uint8 RGB, one row per camera in the dict's order."""
    return np.concatenate([_row(view) for view in views.values()], axis=0)


def _row(view: ViewImages) -> np.ndarray:
    depth = view.depth
    valid = np.isfinite(depth)
    normalised = np.zeros(depth.shape, np.uint8)
    if valid.any():
        low, high = np.nanmin(depth), np.nanmax(depth)
        normalised[valid] = np.round(255 * (1 - (depth[valid] - low) / max(high - low, 1e-6))).astype(np.uint8)
    depth_rgb = cv2.cvtColor(cv2.applyColorMap(normalised, cv2.COLORMAP_VIRIDIS), cv2.COLOR_BGR2RGB)
    depth_rgb[~valid] = 0
    instance_rgb = PALETTE[view.instance % len(PALETTE)]
    return np.concatenate([view.rgb, depth_rgb, instance_rgb], axis=1)


def preview_fresh_scene(rig_path: str, seed: int, size: int, out: str | Path) -> None:
    rig = load_rig(rig_path)
    _write_png(out, montage(render_views(make_scene(seed), rig.resized(size, rig.height_for_width(size)).cameras)))


def preview_dataset_scene(dataset_dir: str | Path, scene_id: str | None, out: str | Path) -> None:
    if scene_id is None:
        scene_id = read_dataset_index(dataset_dir).splits["train"][0]
    _write_png(out, montage(read_scene(scene_dir(dataset_dir, scene_id)).views))


def _write_png(path: str | Path, rgb: np.ndarray) -> None:
    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {path}")
