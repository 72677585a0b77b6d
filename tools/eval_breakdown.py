"""Where a model fails: a `slotlifter eval` report's per-image FG-ARI, grouped by what each image shows.

    python tools/eval_breakdown.py eval/test/report.json --data data/tabletop-64 [--novel] [--refined]

Prints markdown tables: mean FG-ARI (NV-FG-ARI with --novel; the snapped masks' scores of an
`slotlifter eval --refine-masks` report with --refined) by the number of objects visible in the
image, by how many of them touch another object, by the smallest object's area and by the
foreground area, all measured on the ground-truth instance image. Reports made with `--rig` render
other views than the data set's and are refused.
"""

from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from slotlifter_node.data.format import read_scene_meta, read_view, scene_dir


@dataclass(frozen=True)
class ImageFacts:
    """What one ground-truth instance image (H, W; 0 = table and background) shows."""

    visible_objects: int
    touching_objects: int  # objects with a pixel 8-adjacent to another object's pixel
    smallest_object_px: int
    foreground_px: int


def image_facts(instance: np.ndarray) -> ImageFacts:
    ids = [int(i) for i in np.unique(instance) if i > 0]
    areas = [int((instance == i).sum()) for i in ids]
    return ImageFacts(len(ids), sum(_touches_another(instance, i) for i in ids), min(areas, default=0), sum(areas))


def _touches_another(instance: np.ndarray, object_id: int) -> bool:
    grown = cv2.dilate((instance == object_id).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    neighbours = instance[grown]
    return bool(((neighbours > 0) & (neighbours != object_id)).any())


def scored_images(report: dict, data_dir: Path, novel: bool, refined: bool = False) -> list[tuple[ImageFacts, float]]:
    """(facts, score) for every image of the report with a defined score, in report order."""
    if report.get("rig"):
        raise ValueError(f"report was made with --rig {report['rig']}: its views are not the data set's images")
    metric = ("refined_" if refined else "") + ("nv_fg_ari" if novel else "fg_ari")
    if refined and report.get("refinement") is None:
        raise ValueError("report has no refined scores: make it with slotlifter eval --refine-masks")
    pairs = []
    for scene in report["scenes"]:
        directory = scene_dir(data_dir, scene["scene_id"])
        meta = read_scene_meta(directory, with_meshes=False)
        cameras = meta.novel_cameras if novel else meta.source_cameras
        if len(cameras) != len(scene[metric]):
            raise ValueError(f"scene {scene['scene_id']}: report has {len(scene[metric])} {metric} scores, "
                             f"the data set {len(cameras)} {'novel' if novel else 'source'} views")
        for camera, score in zip(cameras, scene[metric]):
            if score is not None and not math.isnan(score):
                pairs.append((image_facts(read_view(directory, camera).instance), float(score)))
    return pairs


def grouped_means(pairs: list[tuple[ImageFacts, float]], key: Callable[[ImageFacts], object]) -> dict:
    """bin -> (images, mean score), bins sorted."""
    groups: dict = defaultdict(list)
    for facts, score in pairs:
        groups[key(facts)].append(score)
    return {name: (len(scores), float(np.mean(scores))) for name, scores in sorted(groups.items())}


def _size_bin(pixels: int, edges: tuple[int, int]) -> str:
    low, high = edges
    return f"a: < {low}" if pixels < low else f"b: {low}-{high - 1}" if pixels < high else f"c: >= {high}"


GROUPINGS: dict[str, Callable[[ImageFacts], object]] = {
    "visible objects": lambda f: f.visible_objects,
    "objects touching another (4 = 4 or more)": lambda f: min(f.touching_objects, 4),
    "smallest visible object, pixels": lambda f: _size_bin(f.smallest_object_px, (30, 100)),
    "foreground pixels": lambda f: _size_bin(f.foreground_px, (300, 800)),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", type=Path)
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--novel", action="store_true", help="NV-FG-ARI on the novel views instead")
    parser.add_argument("--refined", action="store_true", help="the snapped masks' scores (refined_*) instead of the model's own")
    args = parser.parse_args()
    pairs = scored_images(json.loads(args.report.read_text()), args.data, args.novel, args.refined)
    metric = ("refined " if args.refined else "") + ("NV-FG-ARI" if args.novel else "FG-ARI")
    print(f"{len(pairs)} images, mean {metric} {np.mean([score for _, score in pairs]):.3f}")
    for title, key in GROUPINGS.items():
        print(f"\n{title}\n\n| bin | images | mean {metric} |\n| --- | --- | --- |")
        for name, (count, mean) in grouped_means(pairs, key).items():
            print(f"| {name} | {count} | {mean:.3f} |")


if __name__ == "__main__":
    main()
