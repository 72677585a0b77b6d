"""Image and segmentation metrics, as the paper reports them (spec section 5).

Segmentation metrics take integer label images: ground truth with 0 = background (table and
empty space) and 1..n objects; predictions are the argmax slot per pixel. Scores are computed
per image; `scene_average` then averages per scene and over scenes.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from scipy.optimize import linear_sum_assignment
from torch import Tensor


def psnr(prediction: Tensor, target: Tensor) -> float:
    """Peak signal-to-noise ratio in dB of images in [0, 1] (any equal shapes)."""
    mse = torch.mean((prediction.float() - target.float()) ** 2).item()
    return math.inf if mse == 0 else -10.0 * math.log10(mse)


def _gaussian_window(size: int, sigma: float) -> Tensor:
    """(size, size) normalised Gaussian."""
    coords = torch.arange(size, dtype=torch.float64) - (size - 1) / 2
    profile = torch.exp(-(coords**2) / (2 * sigma**2))
    profile /= profile.sum()
    return torch.outer(profile, profile)


def ssim(prediction: Tensor, target: Tensor, window_size: int = 11, sigma: float = 1.5) -> float:
    """Structural similarity (Wang et al. 2004) of two images [3, H, W] in [0, 1].

    The usual constants (K1 = 0.01, K2 = 0.03, data range 1) and an 11x11 Gaussian window of
    sigma 1.5, evaluated only where the window fits inside the image, averaged over channels.
    """
    if prediction.shape != target.shape or prediction.dim() != 3:
        raise ValueError(f"ssim wants two [C, H, W] images of one shape, got {tuple(prediction.shape)} and {tuple(target.shape)}")
    channels = prediction.shape[0]
    window = _gaussian_window(window_size, sigma).expand(channels, 1, window_size, window_size)
    x, y = prediction.double()[None], target.double()[None]

    def blur(image: Tensor) -> Tensor:
        return F.conv2d(image, window, groups=channels)

    mu_x, mu_y = blur(x), blur(y)
    var_x = blur(x * x) - mu_x**2
    var_y = blur(y * y) - mu_y**2
    cov = blur(x * y) - mu_x * mu_y
    c1, c2 = 0.01**2, 0.03**2
    ssim_map = ((2 * mu_x * mu_y + c1) * (2 * cov + c2)) / ((mu_x**2 + mu_y**2 + c1) * (var_x + var_y + c2))
    return ssim_map.mean().item()


def _contingency(labels_true: np.ndarray, labels_pred: np.ndarray) -> np.ndarray:
    """(classes_true, classes_pred) int64 count table."""
    _, true_index = np.unique(labels_true, return_inverse=True)
    _, pred_index = np.unique(labels_pred, return_inverse=True)
    table = np.zeros((true_index.max() + 1, pred_index.max() + 1), dtype=np.int64)
    np.add.at(table, (true_index, pred_index), 1)
    return table


def adjusted_rand_index(labels_true: np.ndarray, labels_pred: np.ndarray) -> float:
    """Adjusted Rand index of two labellings of the same pixels (any shape, flattened).

    The same value as scikit-learn's `adjusted_rand_score`, computed from the pair-confusion
    matrix, including its convention that identical partitions (also the one-cluster and
    all-singletons cases) score 1.0.
    """
    labels_true, labels_pred = np.ravel(labels_true), np.ravel(labels_pred)
    if labels_true.shape != labels_pred.shape:
        raise ValueError(f"ARI needs equally many labels, got {labels_true.size} and {labels_pred.size}")
    if labels_true.size == 0:
        raise ValueError("ARI of zero pixels is undefined")
    table = _contingency(labels_true, labels_pred)
    n = labels_true.size
    sum_squares = int((table**2).sum())
    # ordered pairs: same-in-pred-only, same-in-true-only, same-in-both, different-in-both
    pred_only = int((table * table.sum(axis=0)).sum()) - sum_squares
    true_only = int((table.T * table.sum(axis=1)).sum()) - sum_squares
    both = sum_squares - n
    neither = n * n - pred_only - true_only - sum_squares
    if pred_only == 0 and true_only == 0:
        return 1.0
    numerator = 2.0 * (both * neither - true_only * pred_only)
    denominator = (both + true_only) * (true_only + neither) + (both + pred_only) * (pred_only + neither)
    return numerator / denominator


def foreground_ari(gt_instance: np.ndarray, predicted: np.ndarray) -> float | None:
    """ARI restricted to ground-truth foreground pixels (gt != 0); None when there are none."""
    foreground = np.ravel(gt_instance) != 0
    if not foreground.any():
        return None
    return adjusted_rand_index(np.ravel(gt_instance)[foreground], np.ravel(predicted)[foreground])


def matched_miou(gt_instance: np.ndarray, predicted: np.ndarray) -> float | None:
    """Mean IoU of the ground-truth objects (ids >= 1 present in the image), each matched one to
    one to a predicted segment by the Hungarian algorithm on IoU; an object left without a
    segment scores 0. None when the image shows no object."""
    gt, pred = np.ravel(gt_instance), np.ravel(predicted)
    objects = [i for i in np.unique(gt) if i != 0]
    if not objects:
        return None
    segments = np.unique(pred)
    gt_masks = gt[None, :] == np.asarray(objects)[:, None]
    pred_masks = pred[None, :] == segments[:, None]
    intersection = gt_masks.astype(np.int64) @ pred_masks.T.astype(np.int64)
    union = gt_masks.sum(1)[:, None] + pred_masks.sum(1)[None, :] - intersection
    iou = intersection / union
    rows, cols = linear_sum_assignment(iou, maximize=True)
    return float(iou[rows, cols].sum() / len(objects))


def depth_error(predicted: np.ndarray, truth: np.ndarray, where: np.ndarray | None = None) -> float | None:
    """Mean absolute error of rendered distances (H, W) against the true ones (NaN = no surface),
    over the pixels with a surface (and `where`, (H, W) bool, if given); None if there are none."""
    scored = np.isfinite(truth) if where is None else np.isfinite(truth) & where
    return float(np.abs(predicted[scored] - truth[scored]).mean()) if scored.any() else None


def scene_average(per_scene: list[list[float | None]]) -> float | None:
    """Mean over scenes of each scene's mean over its images; images scored None (nothing to
    score) and scenes left empty are skipped. None when nothing was scored at all."""
    scene_means = [float(np.mean(values)) for values in ([v for v in scene if v is not None] for scene in per_scene) if values]
    return float(np.mean(scene_means)) if scene_means else None


def paired_difference(a: dict, b: dict) -> tuple[int, float, float, float, float, int] | None:
    """Two checkpoints' scores {scene: value} paired by scene: (scenes, mean A, mean B, mean B - A,
    its standard error, scenes where B > A) over the scenes both hold; None if they share none.
    Pairing removes the scenes' own spread, far larger than most differences between checkpoints."""
    shared = [scene for scene in a if scene in b]
    if not shared:
        return None
    diffs = [b[s] - a[s] for s in shared]
    mean_diff = sum(diffs) / len(diffs)
    spread = math.sqrt(sum((d - mean_diff) ** 2 for d in diffs) / (len(diffs) - 1)) if len(diffs) > 1 else 0.0
    return (len(shared), sum(a[s] for s in shared) / len(shared), sum(b[s] for s in shared) / len(shared),
            mean_diff, spread / math.sqrt(len(diffs)), sum(d > 0 for d in diffs))
