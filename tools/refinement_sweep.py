"""Score settings of the mask refinement, or of the masks at the measured surface, on the same renders.

`slotlifter eval --refine-masks` renders every view of a scene and refines once; choosing the
refinement's settings that way renders every scene again per setting. This renders each scene once
(its slot probabilities and depth, no colour; kept in `--cache`), then scores the source views'
refined masks and the novel views' masks carried over from them for each `--variant`, and the
masks read at the measured surface (`slotlifter eval --surface-masks`, no refinement) for each
`--surface` setting, which renders only those segments again. Select settings on val scenes, never test.

    python tools/refinement_sweep.py --checkpoint models/slotlifter-tabletop.pt --data data/tabletop-64 \\
        --split val --scenes 10:40 --points-per-ray 64 --cache runs/sweep-cache \\
        --variant rendered measured_surfaces=False --variant tol0.01 surface_tolerance=0.01 --true-depth \\
        --surface defaults --surface narrow half_width=0.02 box_floor=-0.3733

Two checkpoints on the same scenes, scene by scene (each sweep's `--scores-out` files, in the same order):
`--combine NEW_10-40.json NEW_40-70.json --against OLD_10-40.json OLD_40-70.json`.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.data.datasets import FullView, SceneRayDataset, open_scenes
from slotlifter_node.model.measured_depth import SurfaceSearch
from slotlifter_node.perception.mask_refinement import MaskRefinement, refine_probabilities
from slotlifter_node.perception.surface_masks import SurfaceMasks, SurfaceRenderer
from slotlifter_node.training import metrics
from slotlifter_node.training.checkpoint import load_checkpoint
from slotlifter_node.training.evaluate import ViewPrediction, at_measured_surface, measured_distance, refined_from_sources, render_view
from slotlifter_node.types import SourceViews


METRIC_NAMES = ("FG-ARI", "ARI", "mIoU", "NV-FG-ARI", "NV-ARI", "NV-mIoU")
TABLE_HEAD = "| setting | " + " | ".join(METRIC_NAMES) + " |\n|" + " --- |" * (len(METRIC_NAMES) + 1)


@dataclass(frozen=True)
class Rendered:
    """One scene's renders: the encoded source views (`SourceViews`, batch of one), and per view
    (its `FullView`, its `ViewPrediction` without colour), the source views in encoding order."""

    source: SourceViews
    sources: list[tuple[FullView, ViewPrediction]]
    novel: list[tuple[FullView, ViewPrediction]]


def render_scenes(args, model, preset) -> list[Rendered]:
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


class SurfaceScorer:
    """Scores the masks read at the measured surface; keeps each scene's encoding and measured
    distances (they do not depend on the segment's width, samples or box)."""

    def __init__(self, model) -> None:
        self.model = model
        self._encodings: dict[int, object] = {}
        self._distances: dict[tuple[int, str, SurfaceSearch], tuple] = {}

    @torch.no_grad()
    def score(self, index: int, scene: Rendered, renderer: SurfaceRenderer) -> tuple[tuple, tuple]:
        """(source scores, novel scores) of scene `index`, as `score_variant`."""
        search = renderer.masks.search
        if index not in self._encodings:
            self._encodings[index] = self.model.encode_scene(scene.source)
        encoding = self._encodings[index]

        def segmentation(view: FullView, prediction: ViewPrediction) -> np.ndarray:
            key = (index, view.name, search)
            if key not in self._distances:
                self._distances[key] = measured_distance(view, prediction, scene.source, search)
            return at_measured_surface(renderer, encoding, view, prediction, *self._distances[key], 4096).segmentation

        return tuple(_scores([(_truth(v), segmentation(v, p)) for v, p in part]) for part in (scene.sources, scene.novel))


def parse_settings(cls, option: str, items: list[str]):
    """["NAME", "field=value", ...] -> (NAME, `cls` with those fields set; "None" sets None)."""
    name, *settings = items
    types = {f.name: f.type for f in fields(cls)}
    overrides = {}
    for setting in settings:
        key, _, value = setting.partition("=")
        if key not in types:
            raise SystemExit(f"{option} {name}: {cls.__name__} has no field {key!r} (fields: {', '.join(types)})")
        default = getattr(cls(), key)
        if value == "None":
            overrides[key] = None
        elif isinstance(default, bool):
            overrides[key] = value == "True"
        else:
            overrides[key] = float(value) if default is None else type(default)(value)
    return name, cls(**overrides)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", type=Path)
    parser.add_argument("--data", type=Path)
    parser.add_argument("--split", default="val", choices=("train", "val", "test"))
    parser.add_argument("--scenes", default="0:10", help="START:STOP of the split (default: %(default)s)")
    parser.add_argument("--points-per-ray", type=int, default=None)
    parser.add_argument("--cache", type=Path, default=None, help="folder keeping each scene's renders for later sweeps")
    parser.add_argument("--variant", nargs="+", action="append", default=[], metavar="NAME [FIELD=VALUE ...]",
                        help="a MaskRefinement setting to score besides the defaults (repeatable)")
    parser.add_argument("--true-depth", action="store_true", help="also score the defaults from the novel views' true depth")
    parser.add_argument("--surface", nargs="+", action="append", default=[], metavar="NAME [FIELD=VALUE ...]",
                        help="a SurfaceMasks setting whose masks at the measured surface to score (repeatable)")
    parser.add_argument("--scores-out", type=Path, default=None, help="JSON file for every setting's per-scene scores")
    parser.add_argument("--combine", nargs="+", type=Path, default=None, metavar="SCORES",
                        help="print the table over the scenes of these --scores-out files instead (no other option is read)")
    parser.add_argument("--against", nargs="+", type=Path, default=None, metavar="SCORES",
                        help="with --combine: another checkpoint's --scores-out files of the same scenes, in the same order; "
                        "print each setting both hold paired scene by scene (--combine's minus these)")
    args = parser.parse_args()
    if args.combine:
        return print_combined(args.combine) if args.against is None else print_paired(args.against, args.combine)
    if args.checkpoint is None or args.data is None:
        parser.error("--checkpoint and --data are needed (unless --combine)")
    variants = [("own masks", None, False), ("defaults", MaskRefinement(), False)]
    variants += [(*parse_settings(MaskRefinement, "--variant", items), False) for items in args.variant]
    if args.true_depth:
        variants.append(("defaults, from the true depth", MaskRefinement(), True))
    surfaces = [parse_settings(SurfaceMasks, "--surface", items) for items in args.surface]
    configure_cpu_runtime()
    model, preset, _ = load_checkpoint(args.checkpoint, map_location="cpu")
    model.eval()
    if args.points_per_ray is not None:
        model = model.with_points_per_ray(args.points_per_ray)
    scenes = render_scenes(args, model, preset)
    print(f"{args.split} scenes {args.scenes} ({len(scenes)}), {args.checkpoint}\n")
    print(TABLE_HEAD)
    rows = [(name, lambda i, scene, r=refinement, t=true_depth: score_variant(scene, r, t)) for name, refinement, true_depth in variants]
    scorer = SurfaceScorer(model)
    renderers = [(name, SurfaceRenderer.of(model, preset.train, masks)) for name, masks in surfaces]
    rows += [(f"at the measured surface: {name}", lambda i, scene, r=renderer: scorer.score(i, scene, r)) for name, renderer in renderers]
    scored = {}
    for name, score in rows:
        scored[name] = [score(i, scene) for i, scene in enumerate(tqdm(scenes, desc=name, unit="scene", leave=False))]
        print_row(name, scored[name])
        if args.scores_out is not None:
            args.scores_out.write_text(json.dumps(scored))


def print_row(name: str, per_scene: list) -> None:
    """One table row: the scene averages of per-scene (source, novel) (FG-ARI, ARI, mIoU) lists."""
    row = [metrics.scene_average([s[role][m] for s in per_scene]) for role in (0, 1) for m in range(3)]
    print(f"| {name} | " + " | ".join("n/a" if v is None else f"{v:.3f}" for v in row) + " |", flush=True)


def combined_scores(paths: list[Path]) -> dict[str, list]:
    """{setting: per-scene scores} over the scenes of several `--scores-out` files, in their order."""
    parts = [json.loads(path.read_text()) for path in paths]
    return {name: [scene for part in parts for scene in part[name]] for name in parts[0]}


def print_combined(paths: list[Path]) -> None:
    """The table over the scenes of several `--scores-out` files (sweeps of other scene ranges)."""
    scores = combined_scores(paths)
    print(f"{len(next(iter(scores.values())))} scenes of {', '.join(map(str, paths))}\n")
    print(TABLE_HEAD)
    for name, per_scene in scores.items():
        print_row(name, per_scene)


def scene_means(per_scene: list, role: int, metric: int) -> dict[int, float]:
    """{scene position: its mean of one role's (0 source, 1 novel) metric} for the scenes that scored it."""
    means = {i: metrics.scene_average([scene[role][metric]]) for i, scene in enumerate(per_scene)}
    return {i: mean for i, mean in means.items() if mean is not None}


def paired_rows(base: dict[str, list], other: dict[str, list]) -> list[str]:
    """Table rows, one a setting both hold: each metric's paired difference other - base over the
    scenes (the standard error, the scenes where other is higher). Scenes pair by position."""
    rows = []
    for name in (name for name in other if name in base):
        if len(base[name]) != len(other[name]):
            raise ValueError(f"{name!r}: {len(other[name])} scenes against {len(base[name])}; pair the same scenes")
        cells = []
        for role in (0, 1):
            for metric in range(3):
                result = metrics.paired_difference(scene_means(base[name], role, metric), scene_means(other[name], role, metric))
                cells.append("n/a" if result is None else f"{result[3]:+.3f} ({result[4]:.3f}, {result[5]})")
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return rows


def print_paired(base_paths: list[Path], other_paths: list[Path]) -> None:
    """Each setting of `other_paths` minus the same setting of `base_paths`, scene by scene."""
    base, other = combined_scores(base_paths), combined_scores(other_paths)
    print(f"{', '.join(map(str, other_paths))} minus {', '.join(map(str, base_paths))}: paired difference "
          "(standard error, scenes higher)\n")
    print(TABLE_HEAD)
    print("\n".join(paired_rows(base, other)))

if __name__ == "__main__":
    main()
