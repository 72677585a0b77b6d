"""Which objects a checkpoint merges into a neighbour or loses to the background, by object size.

    python tools/object_merges.py CHECKPOINT [CHECKPOINT ...] [--scenes 11] [--points-per-ray 64]
    python tools/object_merges.py --labels runs/exp/rgbd-labels [--scenes 50]

Renders each checkpoint's segmentation (argmax slot) of every view of the first val scenes, and
for the source views also the segmentation refined with the camera image (`--refine-masks`'s).
Then, per ground-truth object and view, grouped by the pixels the object covers in that view:
the best IoU of any predicted segment, the share found (IoU >= 0.5), the share merged (most of
its pixels carry a segment that most of another object's pixels carry, i.e. it went to a
neighbour's slot) and the share lost (most of its pixels are background). FG-ARI weighs pixels,
so it hardly sees small objects; a grasp planner sees every object.

--labels DIR scores a pseudo-label folder the same way instead (on the first train scenes, which
the labels cover): what the training loss asks of the model, object size by object size.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.data.datasets import SceneRayDataset, open_scenes
from slotlifter_node.data.pseudo_label_files import NO_LABEL
from slotlifter_node.model.presets import load_preset
from slotlifter_node.perception.mask_refinement import MaskRefinement
from slotlifter_node.training.checkpoint import load_checkpoint
from slotlifter_node.training.evaluate import render_view

SIZE_CLASSES = ((0, 30, "< 30 px"), (30, 100, "30-99 px"), (100, 10**9, ">= 100 px"))


def object_outcomes(segmentation: np.ndarray, instance: np.ndarray) -> list[tuple[int, float, bool, bool]]:
    """(H, W) predicted segment ids and ground-truth instance ids (0 = background in both) ->
    per object: (pixels, best IoU, merged, lost)."""
    segments = [s for s in np.unique(segmentation) if s != 0]
    owner = {s: int(np.bincount(instance[segmentation == s]).argmax()) for s in segments}
    outcomes = []
    for obj in np.unique(instance[instance != 0]):
        truth = instance == obj
        ious = [(truth & (segmentation == s)).sum() / (truth | (segmentation == s)).sum() for s in segments]
        majority = int(np.bincount(segmentation[truth]).argmax())
        outcomes.append((int(truth.sum()), max(ious, default=0.0), majority != 0 and owner[majority] != obj, majority == 0))
    return outcomes


@torch.no_grad()
def checkpoint_outcomes(checkpoint: Path, data: Path, scenes: int, points_per_ray: int | None) -> dict[tuple[str, str], list]:
    """(view role, "raw" | "refined") -> every object outcome over the first `scenes` val scenes."""
    model, preset, _ = load_checkpoint(checkpoint, map_location="cpu")
    if points_per_ray:
        model = model.with_points_per_ray(points_per_ray)
    model.eval()
    dataset = SceneRayDataset(open_scenes(data, "val", num_source_views=preset.data.num_source_views), preset.data, ray_batch=1)
    refinement = MaskRefinement()
    outcomes = defaultdict(list)
    for index in tqdm(range(min(scenes, len(dataset))), desc=checkpoint.name, unit="scene"):
        scene = dataset.full_scene(index)
        encoding = model.encode_scene(scene.source.batched())
        for view in scene.views:
            source = view.role == "source"
            rendered = render_view(model, encoding, view, dataset.near, dataset.far, 4096, refinement if source else None, with_colour=False)
            instance = view.target.instance.reshape(view.height, view.width).numpy()
            outcomes[(view.role, "raw")] += object_outcomes(rendered.slot_probs.argmax(0).numpy(), instance)
            if source:
                outcomes[(view.role, "refined")] += object_outcomes(rendered.refined_probs.argmax(0).numpy(), instance)
    return outcomes


def label_outcomes(labels: Path, data: Path, scenes: int) -> dict[tuple[str, str], list]:
    """(view role, "labels") -> every object outcome of the pseudo-labels over the first `scenes` train scenes."""
    dataset = SceneRayDataset(open_scenes(data, "train"), load_preset("tabletop-small").data, ray_batch=1, pseudo_labels=labels)
    outcomes = defaultdict(list)
    for index in tqdm(range(min(scenes, len(dataset))), desc=labels.name, unit="scene"):
        for view in dataset.full_scene(index).views:
            label = view.target.pseudo_label.reshape(view.height, view.width).numpy()
            if (label == NO_LABEL).all():
                continue
            instance = view.target.instance.reshape(view.height, view.width).numpy()
            outcomes[(view.role, "labels")] += object_outcomes(np.maximum(label, 0), instance)
    return outcomes


def report(name: str, outcomes: dict[tuple[str, str], list]) -> str:
    lines = [f"## {name}", "", "| views | masks | object size | objects | mean best IoU | found | merged | lost |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for (role, kind), rows in sorted(outcomes.items(), key=lambda item: (item[0][0] != "source", item[0][1])):
        table = np.array(rows, dtype=float)
        for low, high, label in SIZE_CLASSES:
            part = table[(table[:, 0] >= low) & (table[:, 0] < high)]
            if len(part):
                lines.append(f"| {role} | {kind} | {label} | {len(part)} | {part[:, 1].mean():.3f} | {(part[:, 1] >= 0.5).mean():.3f} | {part[:, 2].mean():.3f} | {part[:, 3].mean():.3f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", type=Path, nargs="*")
    parser.add_argument("--labels", type=Path, help="score this pseudo-label folder on train scenes instead")
    parser.add_argument("--data", type=Path, default=Path("data/tabletop-64"))
    parser.add_argument("--scenes", type=int, default=11)
    parser.add_argument("--points-per-ray", type=int, default=64)
    args = parser.parse_args()
    configure_cpu_runtime()
    if args.labels:
        print(report(str(args.labels), label_outcomes(args.labels, args.data, args.scenes)))
    for checkpoint in args.checkpoints:
        print(report(str(checkpoint), checkpoint_outcomes(checkpoint, args.data, args.scenes, args.points_per_ray)))


if __name__ == "__main__":
    main()
