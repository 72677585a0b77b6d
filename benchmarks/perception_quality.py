"""Perception quality and latency against simulator ground truth: SlotLifter vs RANSAC + DBSCAN.

    python benchmarks/perception_quality.py [--checkpoint models/slotlifter-tabletop.pt] [--scenes 12]

On held-out simulated scenes (seeds no training set uses) it scores both methods per object:
3D F-score at 1 and 2 cm and Chamfer distance against the visible ground-truth surface, mask IoU
per camera after Hungarian matching, and the UOIS overlap precision/recall/F-measure with the
share of objects at F >= 0.75; separately for scenes with touching objects. Then id switches
over a live-rig sequence (a pick, a move, an add) and the latency per 4-camera frame set at
each render resolution, per sampling mode and precision (the faster modes are also scored for
quality beside the default). The baseline segments ground-truth depth. SlotLifter's slots come
from RGB; by default (`depth_segments`) the same depth images' connected surfaces above the table
are divided among them; "slots only" keeps one object per slot; "RGB only" never reads depth.
Writes `benchmarks/results/perception_quality.md` (with the command that made it).

    python benchmarks/perception_quality.py --screen --checkpoint CANDIDATE.pt

scores only the three SlotLifter modes a new checkpoint changes most (default, slots only, RGB
only), and the first two with the masks read at the measured surface, on the same held-out
scenes, the same rows as the full run's: a checkpoint's screen before the full run (the three
modes alone: 12 scenes in 75 s here, one thread beside a second screen, against 17 min for the
full run at two threads; 100 scenes in about 10 min).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import open3d as o3d
import torch
import trimesh
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree
from tqdm import tqdm

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.frames import CameraFrame, FrameSet, SceneObjects
from slotlifter_node.geometry.rig import Rig, load_rig
from slotlifter_node.model.presets import PRESETS
from slotlifter_node.model.slotlifter import SlotLifter
from slotlifter_node.perception import Perception, PerceptionConfig
from slotlifter_node.perception.baseline import BaselineConfig, ClusteringBaseline
from slotlifter_node.perception.clouds import points_from_z_depth, voxel_groups
from slotlifter_node.perception.mask_refinement import MaskRefinement
from slotlifter_node.perception.rendering import SurfaceSampling
from slotlifter_node.perception.surface_masks import SurfaceMasks
from slotlifter_node.precision import native_bfloat16
from slotlifter_node.training.checkpoint import load_checkpoint
from slotlifter_sim.live import LiveRigConfig, LiveSimRig
from slotlifter_sim.renderer import SceneRenderer
from slotlifter_sim.scenes import make_scene
from slotlifter_sim.generate import scene_seed

ROOT = Path(__file__).resolve().parents[1]
HELD_OUT_DATASET_SEED = 90_210  # training sets use small dataset seeds (0 by default)
TOUCH_DISTANCE = 0.002  # metres: meshes closer than this touch
GT_VOXEL = 0.002  # metres: ground-truth surface points are thinned to this spacing
F_THRESHOLDS = (0.01, 0.02)


@dataclass(frozen=True, eq=False)
class SceneTruth:
    """instance: camera -> (H, W) ids (0 background); surfaces: object id -> (N, 3) visible points."""

    instance: dict[str, np.ndarray]
    surfaces: dict[int, np.ndarray]
    touching: bool


@dataclass(frozen=True)
class ObjectScore:
    """One ground-truth object's scores (0 and NaN Chamfer when nothing matched it)."""

    f_scores: tuple[float, ...]
    chamfer_mm: float
    mask_f: float
    mask_iou: dict[str, float]


@dataclass(frozen=True)
class SceneScore:
    touching: bool
    objects: tuple[ObjectScore, ...]
    matched_pixels: int
    predicted_pixels: int
    true_pixels: int


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    model, preset, trained, rig = set_up(args)
    config = PerceptionConfig(render_size=(args.render_size, args.render_size), chunk_size=args.chunk_size,
                              slot_prob_threshold=args.slot_prob_threshold)
    methods, quality_only = compared_methods(model, preset, config, rig, args)
    quality = {
        name: score_held_out_scenes(make(), rig, args.scenes, name, depth_noise=args.depth_noise) for name, make in {**methods, **quality_only}.items()
    }
    live, latency = {}, {}
    if not args.screen:
        # warm start is judged on the live sequence, where consecutive frame sets are alike
        methods["SlotLifter, warm start"] = lambda: Perception(model, preset, dataclasses.replace(config, warm_start=True), rig)
        live = {name: run_live_sequence(make(), rig, args.live_frame_sets, name, args.depth_noise) for name, make in methods.items()}
        latency = {
            (size, mode): measure_latency(Perception(model, preset, dataclasses.replace(config, render_size=(size, size), **settings), rig), rig, args.latency_repeats)
            for size in args.latency_sizes
            for mode, settings in latency_modes(args).items()
        }
    report = format_report(args, trained, quality, live, latency)
    print(report)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(report)
    return 0


def compared_methods(model, preset, config: PerceptionConfig, rig: Rig, args) -> tuple[dict, dict]:
    """(methods scored on the held-out scenes and the live sequence, methods scored on the held-out
    scenes only), each name -> a function making the method. With --screen: the three modes a new
    checkpoint changes most, on the held-out scenes only."""
    slots_only = dataclasses.replace(config, depth_segments=False)
    rgb_only = dataclasses.replace(config, use_measured_depth=False)
    # the masks read at the measured surface (`perception.surface_masks`), which need depth
    at_surface = {f"{name}, masks at the measured surface": dataclasses.replace(variant, surface_masks=SurfaceMasks())
                  for name, variant in (("SlotLifter", config), (SLOTS_ONLY, slots_only))}
    if args.screen:
        return {}, {name: lambda variant=variant: Perception(model, preset, variant, rig)
                    for name, variant in (("SlotLifter", config), (SLOTS_ONLY, slots_only), (RGB_ONLY, rgb_only), *at_surface.items())}
    # the reference: every pixel, all the model's samples, float32 (the pipeline's default before the table skip)
    reference = dataclasses.replace(config, surface_sampling=None, precision="float32")
    whole_rays = dataclasses.replace(config, surface_sampling=SurfaceSampling(background_skip=args.background_skip))
    methods = {
        "SlotLifter": lambda: Perception(model, preset, config, rig),
        "RANSAC+DBSCAN (GT depth)": lambda: ClusteringBaseline(BaselineConfig(), rig.scene_box),
    }
    # the default's fast sampling must show it loses nothing, the slots alone what the geometry adds
    quality_only = {
        SLOTS_ONLY: lambda: Perception(model, preset, slots_only, rig),
        "SlotLifter, whole rays": lambda: Perception(model, preset, whole_rays, rig),
        REFERENCE: lambda: Perception(model, preset, reference, rig),
        RGB_ONLY: lambda: Perception(model, preset, rgb_only, rig),
    }
    # what snapping the masks to the camera images' edges adds to each
    for name, variant in {"SlotLifter": config, SLOTS_ONLY: slots_only, RGB_ONLY: rgb_only}.items():
        refined = dataclasses.replace(variant, mask_refinement=MaskRefinement())
        quality_only[f"{name}, refined masks"] = lambda refined=refined: Perception(model, preset, refined, rig)
    for name, variant in at_surface.items():
        quality_only[name] = lambda variant=variant: Perception(model, preset, variant, rig)
    return methods, quality_only


REFERENCE = "SlotLifter, one pass, float32"
SLOTS_ONLY = "SlotLifter, slots only"
RGB_ONLY = "SlotLifter, RGB only"


def latency_modes(args) -> dict[str, dict]:
    """Sampling mode name -> PerceptionConfig fields; the first is the reference the labels are compared with."""
    skip = SurfaceSampling(background_skip=args.background_skip)
    modes = {}
    for precision in ("float32", "bfloat16"):
        modes[f"one pass, {precision}"] = dict(surface_sampling=None, precision=precision)
        modes[f"table skip {args.background_skip}, {precision}"] = dict(surface_sampling=skip, precision=precision)
    for points in sorted({args.fine_points, 4}, reverse=True):
        sampling = SurfaceSampling(points, background_skip=args.background_skip)
        modes[f"table skip {args.background_skip} + {points} fine points, bfloat16"] = dict(surface_sampling=sampling, precision="bfloat16")
    return modes


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=ROOT / "models" / "slotlifter-tabletop.pt", help="model to evaluate; absent = untrained (flagged loudly)")
    parser.add_argument("--rig", type=Path, default=ROOT / "calibration" / "rigs" / "sim-tabletop-4cam.yaml")
    parser.add_argument("--scenes", type=int, default=12, help="held-out scenes to score")
    parser.add_argument("--size", type=int, default=128, help="native image size the simulated cameras deliver")
    parser.add_argument("--render-size", type=int, default=64, help="SlotLifter render resolution for the quality runs")
    parser.add_argument("--live-frame-sets", type=int, default=50, help="length of the live-rig sequence (pick, move, add)")
    parser.add_argument("--latency-repeats", type=int, default=3)
    parser.add_argument("--latency-sizes", type=int, nargs="+", default=[64, 128], help="render resolutions to time")
    parser.add_argument("--fine-points", type=int, default=8, help="samples per ray of the fine pass in the latency table's fast modes (the pipeline's default is 8)")
    parser.add_argument("--background-skip", type=float, default=PerceptionConfig().surface_sampling.background_skip, help="background probability above which the fine pass skips a pixel")
    parser.add_argument("--chunk-size", type=int, default=PerceptionConfig.chunk_size, help="rays per model call")
    parser.add_argument("--slot-prob-threshold", type=float, default=PerceptionConfig.slot_prob_threshold,
                        help="a pixel's slot probability a cloud point needs (default: PerceptionConfig's)")
    parser.add_argument("--depth-noise", type=float, default=0.0,
                        help="Gaussian noise on every input depth image, metres of sigma at 1 m (sigma = this x z^2); 0 = exact simulated depth")
    parser.add_argument("--screen", action="store_true",
                        help="quality only, for comparing checkpoints: the default, slots-only and RGB-only rows, no baseline, live sequence or latency")
    parser.add_argument("--out", type=Path, help="report file (default: benchmarks/results/perception_quality.md; runs/perception_screen.md with --screen)")
    args = parser.parse_args(argv)
    if args.out is None:
        args.out = ROOT / "runs" / "perception_screen.md" if args.screen else ROOT / "benchmarks" / "results" / "perception_quality.md"
    args.command = " ".join(["python benchmarks/perception_quality.py", *(sys.argv[1:] if argv is None else argv)])
    return args


def set_up(args) -> tuple[SlotLifter, object, bool, Rig]:
    """Deterministic CPU settings, the model (and whether it is trained) and the rig at args.size."""
    configure_cpu_runtime()
    o3d.utility.random.seed(0)
    model, preset, trained = load_model(args.checkpoint)
    return model, preset, trained, load_rig(args.rig).resized(args.size, args.size)


def load_model(checkpoint: Path) -> tuple[SlotLifter, object, bool]:
    if checkpoint.is_file():
        model, preset, _ = load_checkpoint(checkpoint)
        return model, preset, True
    print(f"WARNING: {checkpoint} not found: scoring a freshly initialised, UNTRAINED model", file=sys.stderr)
    torch.manual_seed(0)
    preset = PRESETS["tabletop-small"]
    return SlotLifter(preset.model), preset, False


# ---- ground truth ---------------------------------------------------------------------------


def held_out_frame_set(index: int, rig: Rig, dataset_seed: int = HELD_OUT_DATASET_SEED) -> tuple[FrameSet, SceneTruth]:
    scene = make_scene(scene_seed(dataset_seed, index))
    renderer = SceneRenderer(scene)
    frames, instance = {}, {}
    for camera in rig.cameras:
        view = renderer.render(camera)
        frames[camera.name] = CameraFrame(view.rgb, camera, 0, view.depth)
        instance[camera.name] = view.instance
    frame_set = FrameSet(frames, rig.camera_names, 0, index, rig.frame_id)
    return frame_set, SceneTruth(instance, visible_surfaces(frame_set, instance), touching([o.world_mesh() for o in scene.objects]))


def visible_surfaces(frame_set: FrameSet, instance: dict[str, np.ndarray]) -> dict[int, np.ndarray]:
    """Object id -> the ground-truth depth of every camera back-projected onto it, thinned."""
    points, ids = [], []
    for name, frame in frame_set.frames.items():
        camera_points, valid = points_from_z_depth(frame.camera, frame.depth)
        labels = instance[name].reshape(-1)
        keep = valid & (labels > 0)
        points.append(camera_points[keep])
        ids.append(labels[keep])
    points, ids = np.concatenate(points), np.concatenate(ids)
    return {int(i): voxel_groups(points[ids == i], GT_VOXEL)[0] for i in np.unique(ids)}


def touching(meshes: list[trimesh.Trimesh]) -> bool:
    if len(meshes) < 2:
        return False
    manager = trimesh.collision.CollisionManager()
    for index, mesh in enumerate(meshes):
        manager.add_object(str(index), mesh)
    return manager.min_distance_internal() < TOUCH_DISTANCE


# ---- scoring --------------------------------------------------------------------------------


def score_held_out_scenes(
    method, rig: Rig, count: int, name: str, dataset_seed: int = HELD_OUT_DATASET_SEED, depth_noise: float = 0.0
) -> list[SceneScore]:
    """depth_noise: see `with_depth_noise`; the ground truth keeps the exact depth."""
    scores = []
    for index in tqdm(range(count), desc=f"{name}: held-out scenes", file=sys.stderr):
        frame_set, truth = held_out_frame_set(index, rig, dataset_seed)
        scores.append(score_scene(method.process(with_depth_noise(frame_set, depth_noise, seed=index)), truth))
    return scores


def with_depth_noise(frame_set: FrameSet, sigma_at_1m: float, seed: int) -> FrameSet:
    """The frame set with Gaussian noise on its depth, sigma = sigma_at_1m * z^2 (stereo depth
    error grows with the square of the distance); 0 returns it unchanged."""
    if sigma_at_1m <= 0:
        return frame_set
    rng = np.random.default_rng(seed)
    frames = {}
    for name, frame in frame_set.frames.items():
        depth = frame.depth
        if depth is not None:
            depth = (depth + rng.normal(size=depth.shape) * sigma_at_1m * depth**2).astype(np.float32)
        frames[name] = dataclasses.replace(frame, depth=depth)
    return dataclasses.replace(frame_set, frames=frames)


def match_to_truth(result: SceneObjects, instance: dict[str, np.ndarray]) -> tuple[dict[int, int], np.ndarray, list[int]]:
    """Hungarian matching on the pixel F-measure over all cameras.

    Returns truth id -> index into result.objects, the (truth x predicted) overlap counts, and the truth ids.
    """
    truth_ids = sorted({int(i) for labels in instance.values() for i in np.unique(labels) if i > 0})
    overlap = np.zeros((len(truth_ids), len(result.objects)))
    for name, labels in instance.items():
        for column, obj in enumerate(result.objects):
            hits = np.bincount(labels[obj.masks[name]], minlength=256)
            overlap[:, column] += hits[truth_ids]
    true_sizes = np.array([sum((labels == i).sum() for labels in instance.values()) for i in truth_ids])
    predicted_sizes = np.array([sum(mask.sum() for mask in obj.masks.values()) for obj in result.objects])
    f_measure = 2 * overlap / np.maximum(true_sizes[:, None] + predicted_sizes[None, :], 1)
    rows, cols = linear_sum_assignment(-f_measure) if overlap.size else ([], [])
    matches = {truth_ids[r]: c for r, c in zip(rows, cols) if overlap[r, c] > 0}
    return matches, overlap, truth_ids


def score_scene(result: SceneObjects, truth: SceneTruth) -> SceneScore:
    matches, overlap, truth_ids = match_to_truth(result, truth.instance)
    objects = []
    for row, truth_id in enumerate(truth_ids):
        column = matches.get(truth_id)
        obj = None if column is None else result.objects[column]
        objects.append(score_object(obj, truth_id, truth, overlap[row, column] if obj is not None else 0.0))
    matched = sum(overlap[truth_ids.index(t), c] for t, c in matches.items())
    predicted = sum(int(mask.sum()) for obj in result.objects for mask in obj.masks.values())
    true_pixels = sum(int((labels > 0).sum()) for labels in truth.instance.values())
    return SceneScore(truth.touching, tuple(objects), int(matched), predicted, true_pixels)


def score_object(obj, truth_id: int, truth: SceneTruth, shared_pixels: float) -> ObjectScore:
    if obj is None or len(obj.points) == 0 or truth_id not in truth.surfaces:
        visible_in = [name for name, labels in truth.instance.items() if (labels == truth_id).any()]
        return ObjectScore(tuple(0.0 for _ in F_THRESHOLDS), math.nan, 0.0, {name: 0.0 for name in visible_in})
    surface = truth.surfaces[truth_id]
    to_truth = cKDTree(surface).query(obj.points)[0]
    to_prediction = cKDTree(obj.points).query(surface)[0]
    f_scores = tuple(_f_measure(np.mean(to_truth < t), np.mean(to_prediction < t)) for t in F_THRESHOLDS)
    chamfer_mm = 1000 * (to_truth.mean() + to_prediction.mean()) / 2
    true_pixels = sum((labels == truth_id).sum() for labels in truth.instance.values())
    predicted_pixels = sum(mask.sum() for mask in obj.masks.values())
    mask_iou = {}
    for name, labels in truth.instance.items():
        expected, mask = labels == truth_id, obj.masks[name]
        union = (expected | mask).sum()
        if expected.any():
            mask_iou[name] = float((expected & mask).sum() / union)
    return ObjectScore(f_scores, float(chamfer_mm), 2 * shared_pixels / max(true_pixels + predicted_pixels, 1), mask_iou)


def _f_measure(precision: float, recall: float) -> float:
    return 0.0 if precision + recall == 0 else float(2 * precision * recall / (precision + recall))


# ---- ids over time and latency --------------------------------------------------------------


@dataclass(frozen=True)
class LiveScore:
    """id_switches: times a ground-truth object's matched track id differed from its last one."""

    id_switches: int
    scenes: tuple[SceneScore, ...]


def run_live_sequence(method, rig: Rig, frame_sets: int, name: str, depth_noise: float = 0.0) -> LiveScore:
    live = LiveSimRig(rig, LiveRigConfig(realtime=False, seed=HELD_OUT_DATASET_SEED, frame_sets_per_change=max(1, frame_sets // 3)))
    last_id: dict[int, int] = {}
    switches, scores = 0, []
    for frame_set, _ in zip(live, tqdm(range(frame_sets), desc=f"{name}: live rig", file=sys.stderr)):
        result = method.process(with_depth_noise(frame_set, depth_noise, seed=frame_set.sequence))
        truth = live.truth(frame_set.sequence)
        matches, _, _ = match_to_truth(result, truth.instance)
        for truth_id, column in matches.items():
            track_id = result.objects[column].track_id
            switches += truth_id in last_id and last_id[truth_id] != track_id
            last_id[truth_id] = track_id
        scene_truth = SceneTruth(truth.instance, visible_surfaces(frame_set, truth.instance), touching=False)
        scores.append(score_scene(result, scene_truth))
    return LiveScore(switches, tuple(scores))


def measure_latency(perception: Perception, rig: Rig, repeats: int) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    """Median seconds per stage for one 4-camera frame set (after one warm-up run), and the
    label images of the last run (to compare sampling modes on the same frame set)."""
    frame_set, _ = held_out_frame_set(0, rig)
    results = [perception.process(frame_set) for _ in tqdm(range(repeats + 1), desc="latency", file=sys.stderr)][1:]
    runs = [result.timings for result in results]
    return {stage: statistics.median(run[stage] for run in runs) for stage in runs[0]}, results[-1].labels


def label_agreement(labels: dict[str, np.ndarray], reference: dict[str, np.ndarray]) -> float:
    """Share of pixels (all cameras) whose object label matches the reference's, after matching
    the labels one to one (track ids of two pipelines need not be the same numbers)."""
    truth = np.concatenate([reference[name].ravel() for name in sorted(reference)])
    predicted = np.concatenate([labels[name].ravel() for name in sorted(reference)])
    ids_true, true_index = np.unique(truth, return_inverse=True)
    ids_pred, pred_index = np.unique(predicted, return_inverse=True)
    overlap = np.zeros((len(ids_true), len(ids_pred)))
    np.add.at(overlap, (true_index, pred_index), 1)
    rows, cols = linear_sum_assignment(-overlap)
    return float(overlap[rows, cols].sum() / len(truth))


# ---- report ---------------------------------------------------------------------------------


def summarise(scores: list[SceneScore]) -> list[str]:
    objects = [o for s in scores for o in s.objects]
    if not objects:
        return ["0"] + ["-"] * 8
    matched = sum(s.matched_pixels for s in scores)
    precision = matched / max(sum(s.predicted_pixels for s in scores), 1)
    recall = matched / max(sum(s.true_pixels for s in scores), 1)
    chamfer = [o.chamfer_mm for o in objects if not math.isnan(o.chamfer_mm)]
    ious = [v for o in objects for v in o.mask_iou.values()]
    return [
        str(len(objects)),
        *(f"{np.mean([o.f_scores[i] for o in objects]):.3f}" for i in range(len(F_THRESHOLDS))),
        f"{np.median(chamfer):.1f}" if chamfer else "-",
        f"{np.mean(ious):.3f}",
        f"{precision:.3f}",
        f"{recall:.3f}",
        f"{_f_measure(precision, recall):.3f}",
        f"{100 * np.mean([o.mask_f >= 0.75 for o in objects]):.0f} %",
    ]


def quality_table(quality: dict[str, list[SceneScore]]) -> list[str]:
    """Markdown rows: every method on all scenes, on those with touching objects and on the rest."""
    lines = [
        "| method | scenes | objects | F@1cm | F@2cm | Chamfer mm | mask IoU | overlap P | overlap R | overlap F | F>=0.75 |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, scores in quality.items():
        for subset, chosen in (("all", scores), ("touching", [s for s in scores if s.touching]), ("separated", [s for s in scores if not s.touching])):
            lines.append(f"| {name} | {subset} ({len(chosen)}) | " + " | ".join(summarise(chosen)) + " |")
    return lines


def per_camera_iou(scores: list[SceneScore]) -> dict[str, float]:
    values: dict[str, list[float]] = {}
    for o in (o for s in scores for o in s.objects):
        for name, iou in o.mask_iou.items():
            values.setdefault(name, []).append(iou)
    return {name: float(np.mean(v)) for name, v in sorted(values.items())}


def format_report(args, trained: bool, quality, live, latency) -> str:
    lines = ["# Perception quality and latency", "", f"Made by: `{args.command}`", ""]
    if not trained:
        lines += [f"> **UNTRAINED MODEL**: `{args.checkpoint}` does not exist, so the SlotLifter rows score a freshly", "> initialised network. They show that the pipeline runs, not how well it segments.", ""]
    lines += [
        f"{args.scenes} held-out simulated scenes (dataset seed {HELD_OUT_DATASET_SEED}), rig `{args.rig.name}` at {args.size}x{args.size},",
        *([f"**noisy depth**: every input depth image has Gaussian noise of sigma {args.depth_noise * 1000:g} mm x (z / 1 m)^2 (the scoring uses the exact depth),"]
          if args.depth_noise else []),
        f"SlotLifter rendered at {args.render_size}x{args.render_size}. Per ground-truth object; unmatched objects score 0.",
        "F@1cm/F@2cm: 3D F-score against the visible ground-truth surface; Chamfer: median over matched objects, mm;",
        "IoU: mask IoU per camera after Hungarian matching; P/R/F: UOIS overlap measure over all pixels; F>=0.75: share of objects.",
        "Depth: the baseline segments the ground-truth depth images. SlotLifter by default (`depth_segments`) takes the same",
        "depth's connected surfaces above the table and divides each among the slots that hold a share of it, so that touching",
        f"objects can part. \"{SLOTS_ONLY}\": one object per slot, its mask the slot's; its clouds come from the depth inside",
        f"the masks, and depth on the table plane is background (`use_measured_depth`). \"{RGB_ONLY}\" never reads depth: its",
        "clouds come from the model's rendered depth. SlotLifter renders with the table skip and 8 fine points per ray by",
        "default; \"whole rays\" spends all the model's samples on every ray the skip leaves. The \"refined masks\" rows snap",
        "each camera's native-resolution labels to its image's colour edges (`mask_refinement`, off by default).",
        *(["**Screen** (`--screen`): the default, slots-only and RGB-only rows, the first two also with masks at the measured surface; no baseline, live sequence or latency."]
          if args.screen else []),
        "",
        *quality_table(quality),
    ]
    lines += ["", "Mask IoU per camera:", "", "| method | " + " | ".join(per_camera_iou(next(iter(quality.values())))) + " |"]
    lines.append("| --- " * (1 + len(per_camera_iou(next(iter(quality.values()))))) + "|")
    for name, scores in quality.items():
        lines.append(f"| {name} | " + " | ".join(f"{v:.3f}" for v in per_camera_iou(scores).values()) + " |")
    if live:
        lines += ["", f"Id switches over a {args.live_frame_sets}-frame-set live-rig sequence (pick, move, add):", ""]
        lines += ["| method | id switches | overlap F | F@2cm |", "| --- | --- | --- | --- |"]
        for name, score in live.items():
            summary = summarise(list(score.scenes))
            lines.append(f"| {name} | {score.id_switches} | {summary[7]} | {summary[2]} |")
    if latency:
        lines += latency_table(args, latency)
    return "\n".join(lines) + "\n"


def latency_table(args, latency) -> list[str]:
    lines = ["", f"SlotLifter latency per 4-camera frame set (median of {args.latency_repeats}, {torch.get_num_threads()} threads), seconds:", ""]
    lines += [f"Precision: the network's float type (bfloat16 = autocast; this CPU {'has' if native_bfloat16(torch.device('cpu')) else 'has NO'} native bf16).",
              "Labels: share of pixels labelled as the one-pass float32 render of the same size labels them (ids matched one to one).", ""]
    lines += ["| render size | sampling | encode | render | postprocess | total | labels as one pass |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for (size, mode), (stages, labels) in latency.items():
        reference = latency[(size, "one pass, float32")][1]
        cells = f"{stages['encode']:.3f} | {stages['render']:.3f} | {stages['postprocess']:.3f} | {sum(stages.values()):.3f}"
        lines.append(f"| {size}x{size} | {mode} | {cells} | {label_agreement(labels, reference):.3f} |")
    return lines


if __name__ == "__main__":
    sys.exit(main())
