"""Score settings of the mask refinement against each other on the same renders.

`slotlifter eval --refine-masks` renders every view of a scene and refines once; choosing the
refinement's settings that way renders every scene again per setting. This renders each scene once
(its slot probabilities and depth, no colour; kept in `--cache`), then scores the source views'
refined masks and the novel views' masks carried over from them for each setting. Select settings
on val scenes, never test.

    python tools/refinement_sweep.py --checkpoint models/slotlifter-tabletop.pt --data data/tabletop-64 \\
        --split val --scenes 10:40 --points-per-ray 64 --cache runs/sweep-cache \\
        --variant rendered measured_surfaces=False --variant tol0.01 surface_tolerance=0.01 --true-depth
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.data.datasets import FullView, SceneRayDataset, open_scenes
from slotlifter_node.perception.mask_refinement import MaskRefinement, refine_probabilities
from slotlifter_node.training import metrics
from slotlifter_node.training.checkpoint import load_checkpoint
from slotlifter_node.training.evaluate import ViewPrediction, refined_from_sources, render_view
from slotlifter_node.types import SourceViews


@dataclass(frozen=True)
class Rendered:
    """One scene's renders: the encoded source views (`SourceViews`, batch of one), and per view
    (its `FullView`, its `ViewPrediction` without colour), the source views in encoding order."""

    source: SourceViews
    sources: list[tuple[FullView, ViewPrediction]]
    novel: list[tuple[FullView, ViewPrediction]]


def render_scenes(args) -> list[Rendered]:
    configure_cpu_runtime()
    model, preset, _ = load_checkpoint(args.checkpoint, map_location="cpu")
    model.eval()
    if args.points_per_ray is not None:
        model = model.with_points_per_ray(args.points_per_ray)
    dataset = SceneRayDataset(open_scenes(args.data, args.split, num_source_views=preset.data.num_source_views), preset.data, ray_batch=1)
    start, stop = (int(part) for part in args.scenes.split(":"))
    scenes = []
    for index in tqdm(range(start, min(stop, len(dataset))), desc="render", unit="scene"):
        cached = None if args.cache is None else args.cache / f"{index:03d}.pt"
        if cached is not None and cached.is_file():
            stored = torch.load(cached, weights_only=False)
        else:
            stored = _render_scene(model, dataset, index)
            if cached is not None:
                cached.parent.mkdir(parents=True, exist_ok=True)
                torch.save(stored, cached)
        by_name = {view.name: (view, p) for view, p in stored["rendered"] if view.role == "source"}
        novel = [(view, p) for view, p in stored["rendered"] if view.role == "novel"]
        scenes.append(Rendered(stored["source"], [by_name[name] for name in stored["scene"].source.names], novel))
    return scenes


@torch.no_grad()
def _render_scene(model, dataset, index: int) -> dict:
    scene = dataset.full_scene(index)
    source = scene.source.batched()
    encoding = model.encode_scene(source)
    rendered = [(view, render_view(model, encoding, view, dataset.near, dataset.far, 4096, None, with_colour=False)) for view in scene.views]
    return {"scene": scene, "source": source, "rendered": rendered}


def _truth(view: FullView) -> np.ndarray:
    return view.target.instance.numpy().reshape(view.height, view.width)


def _scores(pairs: list[tuple[np.ndarray, np.ndarray]]) -> tuple[list, list, list]:
    """FG-ARI, ARI, mIoU per (truth, labels) pair."""
    return (
        [metrics.foreground_ari(t, labels) for t, labels in pairs],
        [metrics.adjusted_rand_index(t, labels) for t, labels in pairs],
        [metrics.matched_miou(t, labels) for t, labels in pairs],
    )


def score_variant(scene: Rendered, refinement: MaskRefinement | None, true_depth: bool = False) -> tuple[tuple, tuple]:
    """(source scores, novel scores) of one scene, each (FG-ARI, ARI, mIoU) lists per view; None:
    the model's own masks. true_depth: the novel views start from their true depth instead of the
    rendered one (where they have one), an upper bound on what better novel geometry could give."""
    if refinement is None:
        return tuple(_scores([(_truth(v), p.slot_probs.argmax(0).numpy()) for v, p in part]) for part in (scene.sources, scene.novel))
    probs = torch.stack([p.slot_probs for _, p in scene.sources]).float()
    images = torch.stack([v.target.rgb.reshape(v.height, v.width, 3).permute(2, 0, 1) for v, _ in scene.sources])
    refined = refine_probabilities(probs, images, refinement)
    sources = [replace(p, refined_probs=refined[k]) for k, (_, p) in enumerate(scene.sources)]
    novel = []
    for view, prediction in scene.novel:
        if true_depth:
            truth = view.target.depth.numpy().reshape(prediction.depth.shape)
            prediction = replace(prediction, depth=np.where(np.isfinite(truth), truth, prediction.depth).astype(np.float32))
        novel.append((view, refined_from_sources(view, prediction, scene.source, sources, refinement)))
    source_scores = _scores([(_truth(v), p.refined_segmentation) for (v, _), p in zip(scene.sources, sources)])
    return source_scores, _scores([(_truth(v), p.refined_segmentation) for v, p in novel])


def parse_variant(items: list[str]) -> tuple[str, MaskRefinement]:
    """["NAME", "field=value", ...] -> (NAME, MaskRefinement with those fields set)."""
    name, *settings = items
    types = {f.name: f.type for f in fields(MaskRefinement)}
    overrides = {}
    for setting in settings:
        key, _, value = setting.partition("=")
        if key not in types:
            raise SystemExit(f"--variant {name}: MaskRefinement has no field {key!r} (fields: {', '.join(types)})")
        overrides[key] = value == "True" if types[key] in ("bool", bool) else type(getattr(MaskRefinement(), key))(value)
    return name, MaskRefinement(**overrides)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", required=True, type=Path)
    parser.add_argument("--data", required=True, type=Path)
    parser.add_argument("--split", default="val", choices=("train", "val", "test"))
    parser.add_argument("--scenes", default="0:10", help="START:STOP of the split (default: %(default)s)")
    parser.add_argument("--points-per-ray", type=int, default=None)
    parser.add_argument("--cache", type=Path, default=None, help="folder keeping each scene's renders for later sweeps")
    parser.add_argument("--variant", nargs="+", action="append", default=[], metavar="NAME [FIELD=VALUE ...]",
                        help="a MaskRefinement setting to score besides the defaults (repeatable)")
    parser.add_argument("--true-depth", action="store_true", help="also score the defaults from the novel views' true depth")
    args = parser.parse_args()
    variants = [("own masks", None, False), ("defaults", MaskRefinement(), False)]
    variants += [(*parse_variant(items), False) for items in args.variant]
    if args.true_depth:
        variants.append(("defaults, from the true depth", MaskRefinement(), True))
    scenes = render_scenes(args)
    print(f"{args.split} scenes {args.scenes} ({len(scenes)}), {args.checkpoint}\n")
    print("| setting | FG-ARI | ARI | mIoU | NV-FG-ARI | NV-ARI | NV-mIoU |\n| --- | --- | --- | --- | --- | --- | --- |")
    for name, refinement, true_depth in variants:
        per_scene = [score_variant(scene, refinement, true_depth) for scene in scenes]
        row = [metrics.scene_average([s[role][m] for s in per_scene]) for role in (0, 1) for m in range(3)]
        print(f"| {name} | " + " | ".join("n/a" if v is None else f"{v:.3f}" for v in row) + " |")


if __name__ == "__main__":
    main()
