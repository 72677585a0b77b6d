"""Pictures of what the model renders: GT | render | depth | segmentation, side by side."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def label_colours(count: int) -> np.ndarray:
    """(count, 3) uint8 distinct colours; label 0 (background / slot 0) is dark grey."""
    hues = (np.arange(count) * 0.61803398875) % 1.0  # golden-ratio steps keep neighbours apart
    hsv = np.stack([hues * 180, np.full(count, 200), np.full(count, 230)], axis=-1).astype(np.uint8)[None]
    colours = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0]
    colours[0] = (60, 60, 60)
    return colours


def colour_labels(labels: np.ndarray, count: int = 256) -> np.ndarray:
    """(H, W) integer labels -> (H, W, 3) uint8."""
    return label_colours(count)[np.clip(labels, 0, count - 1)]


def colour_depth(depth: np.ndarray, near: float, far: float) -> np.ndarray:
    """(H, W) depth -> (H, W, 3) uint8, near bright, far dark; NaN black."""
    scaled = np.clip((far - np.nan_to_num(depth, nan=far)) / (far - near), 0.0, 1.0)
    return cv2.applyColorMap((scaled * 255).astype(np.uint8), cv2.COLORMAP_INFERNO)[..., ::-1]


def panel(gt_rgb: np.ndarray, rgb: np.ndarray, depth: np.ndarray, segmentation: np.ndarray, near: float, far: float) -> np.ndarray:
    """One row GT | render | depth | segmentation (H, 4W, 3) uint8.

    gt_rgb, rgb: (H, W, 3) floats in [0, 1]; depth: (H, W) model units; segmentation: (H, W) slot ids.
    """
    to_uint8 = lambda image: (np.clip(image, 0.0, 1.0) * 255).round().astype(np.uint8)  # noqa: E731
    return np.concatenate([to_uint8(gt_rgb), to_uint8(rgb), colour_depth(depth, near, far), colour_labels(segmentation)], axis=1)


def save_png(path: str | Path, image: np.ndarray) -> None:
    """Write an (H, W, 3) uint8 RGB image."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), np.ascontiguousarray(image[..., ::-1])):
        raise OSError(f"could not write {path}")
