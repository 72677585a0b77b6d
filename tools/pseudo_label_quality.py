"""How close a pseudo-label folder comes to the ground truth it never saw: FG-ARI and object outcomes.

    python tools/pseudo_label_quality.py LABELS [LABELS ...] [--data data/tabletop-64] [--start 0] [--scenes 100]

For scenes [start, start + scenes) of the train split that a folder labels: the mean per-view
FG-ARI of its labels against the instance images, per camera role, and per object and view the
outcomes of `object_merges.py` (found, merged into a neighbour, lost to the background) by size.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from object_merges import object_outcomes, report
from slotlifter_node.data.format import read_dataset_index, read_scene, scene_dir
from slotlifter_node.data.pseudo_label_files import read_scene_labels
from slotlifter_node.training.metrics import foreground_ari


def label_quality(labels_dir: Path, data: Path, scene_ids: list[str]) -> tuple[dict[str, list[float]], dict[tuple[str, str], list]]:
    """role -> per-view FG-ARIs, and (role, "labels") -> object outcomes, over the labelled views."""
    aris, outcomes = defaultdict(list), defaultdict(list)
    for scene_id in scene_ids:
        labels = read_scene_labels(labels_dir, scene_id)
        if not labels:
            continue
        record = read_scene(scene_dir(data, scene_id))
        for camera, role in zip(record.meta.cameras, record.meta.roles):
            if camera.name not in labels:
                continue
            instance = record.views[camera.name].instance
            if labels[camera.name].shape != instance.shape:
                raise SystemExit(f"{labels_dir}: scene {scene_id} camera {camera.name}: labels {labels[camera.name].shape}, images {instance.shape}")
            ari = foreground_ari(instance, labels[camera.name])
            if ari is not None:
                aris[role].append(ari)
            outcomes[(role, "labels")] += object_outcomes(labels[camera.name], instance)
    return aris, outcomes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("labels", type=Path, nargs="+")
    parser.add_argument("--data", type=Path, default=Path("data/tabletop-64"))
    parser.add_argument("--start", type=int, default=0)
    parser.add_argument("--scenes", type=int, default=100)
    args = parser.parse_args()
    scene_ids = read_dataset_index(args.data).splits["train"][args.start : args.start + args.scenes]
    for labels_dir in args.labels:
        aris, outcomes = label_quality(labels_dir, args.data, scene_ids)
        print(report(str(labels_dir), outcomes))
        for role, values in sorted(aris.items()):
            print(f"FG-ARI, {role} views: {np.mean(values):.3f} over {len(values)} views")
        print()


if __name__ == "__main__":
    main()
