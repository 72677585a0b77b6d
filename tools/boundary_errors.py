"""How much of a checkpoint's FG-ARI loss lies on object boundaries: render the source views of a
split and score them again with the pixels near a ground-truth boundary relabelled perfectly.

    python tools/boundary_errors.py --checkpoint C --data data/tabletop-64 --split val --scenes 10

For each band width d (pixels from the nearest pixel whose 3x3 neighbourhood holds another
ground-truth label, objects and table alike): the share of foreground pixels in the band, the
error rate in and outside it, and the FG-ARI an oracle would reach that gives every band pixel
the slot its object is matched to (Hungarian matching on pixel overlap). Averaged per image, then
per scene, as `slotlifter eval` does. Objects a few pixels wide have most of their pixels in a
narrow band, so read the error rates beside the oracle's score.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.data.datasets import SceneRayDataset, open_scenes
from slotlifter_node.training import metrics
from slotlifter_node.training.checkpoint import load_checkpoint
from slotlifter_node.training.evaluate import score_scene

BAND_WIDTHS = (1, 2, 3)


def boundary_distance(instance: np.ndarray) -> np.ndarray:
    """(H, W) distance in pixels from each pixel to the nearest boundary pixel (0 on one)."""
    labels = instance.astype(np.int32)
    kernel = np.ones((3, 3), np.uint8)
    grown = cv2.dilate(labels.astype(np.float32), kernel)
    shrunk = cv2.erode(labels.astype(np.float32), kernel)
    boundary = (grown != labels) | (shrunk != labels)
    return cv2.distanceTransform((~boundary).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)


def matched_slots(instance: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """(H, W) the predicted slot each foreground pixel's object is matched to (-1 unmatched, and on
    the background)."""
    foreground = instance > 0
    objects, slots = np.unique(instance[foreground]), np.unique(predicted[foreground])
    overlap = np.array([[np.sum((instance == o) & (predicted == s)) for s in slots] for o in objects])
    rows, cols = linear_sum_assignment(-overlap)
    slot_of = np.full(int(instance.max()) + 1, -1)
    slot_of[objects[rows]] = slots[cols]
    return np.where(foreground, slot_of[instance], -1)


@dataclass(frozen=True)
class BandScore:
    """One image, one band width: pixel counts and the oracle's FG-ARI."""

    band_px: int
    foreground_px: int
    wrong_in_band: int
    wrong_outside: int
    oracle_fg_ari: float | None


def band_scores(instance: np.ndarray, predicted: np.ndarray, widths: tuple[int, ...]) -> dict[int, BandScore]:
    """instance (H, W) ground truth (0 = background), predicted (H, W) argmax slots -> a score per band width."""
    foreground = instance > 0
    target = matched_slots(instance, predicted)
    distance = boundary_distance(instance)
    wrong = foreground & (predicted != target)
    scores = {}
    for width in widths:
        band = foreground & (distance < width)
        oracle = np.where(band, target, predicted)
        scores[width] = BandScore(int(band.sum()), int(foreground.sum()), int((wrong & band).sum()),
                                  int((wrong & ~band).sum()), metrics.foreground_ari(instance, oracle))
    return scores


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--split", default="val")
    parser.add_argument("--scenes", type=int, default=10)
    args = parser.parse_args()
    configure_cpu_runtime()
    model, preset, _ = load_checkpoint(args.checkpoint)
    model.eval()
    dataset = SceneRayDataset(open_scenes(args.data, args.split, num_source_views=preset.data.num_source_views), preset.data, ray_batch=1)
    scores: dict[int, list[list[BandScore]]] = {width: [] for width in BAND_WIDTHS}
    plain: list[list[float | None]] = []
    for index in range(min(args.scenes, len(dataset))):
        _, rendered = score_scene(model, dataset.full_scene(index), dataset.near, dataset.far)
        images = [(view.target.instance.numpy().reshape(view.height, view.width), p.segmentation)
                  for view, p in rendered if view.role == "source"]
        images = [(instance, predicted) for instance, predicted in images if (instance > 0).any()]
        plain.append([metrics.foreground_ari(instance, predicted) for instance, predicted in images])
        per_image = [band_scores(instance, predicted, BAND_WIDTHS) for instance, predicted in images]
        for width in BAND_WIDTHS:
            scores[width].append([image[width] for image in per_image])
    print(f"{len(plain)} scenes, FG-ARI {metrics.scene_average(plain):.3f}\n")
    print("| band width, px | share of foreground | wrong in band | wrong outside | share of errors in band | oracle FG-ARI |")
    print("| --- | --- | --- | --- | --- | --- |")
    for width, per_scene in scores.items():
        flat = [s for scene in per_scene for s in scene]
        band, foreground = sum(s.band_px for s in flat), sum(s.foreground_px for s in flat)
        in_band, outside = sum(s.wrong_in_band for s in flat), sum(s.wrong_outside for s in flat)
        oracle = metrics.scene_average([[s.oracle_fg_ari for s in scene] for scene in per_scene])
        print(f"| {width} | {band / foreground:.1%} | {in_band / band:.1%} | {outside / max(foreground - band, 1):.1%} "
              f"| {in_band / max(in_band + outside, 1):.1%} | {oracle:.3f} |")


if __name__ == "__main__":
    main()
