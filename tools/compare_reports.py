"""Two `slotlifter eval` reports of the same scenes, scene by scene: is B better than A?

    python tools/compare_reports.py A/report.json B/report.json [--metrics psnr fg_ari ...] [--metrics-b ...]

Prints a markdown table: each metric's mean over the scenes both reports scored (per image, then
per scene, as `slotlifter eval` averages), the paired difference B - A with its standard error,
and in how many scenes B scores higher. Pairing by scene removes the scenes' own spread, which is
far larger than the difference between two checkpoints (model card, session 9). `--metrics-b`
pairs other metrics of B with A's (one report against itself: `--metrics fg_ari --metrics-b
refined_fg_ari` scores the snapped masks against the unsnapped, scene by scene).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from slotlifter_node.training.metrics import paired_difference, scene_average

DEFAULT_METRICS = ("psnr", "ssim", "ari", "fg_ari", "miou", "nv_ari", "nv_fg_ari", "nv_miou", "object_depth_error")


def scene_means(report: dict, metric: str) -> dict[str, float]:
    """{scene id: the scene's mean over its scored images} for the scenes that scored `metric`."""
    means = {}
    for scene in report["scenes"]:
        mean = scene_average([scene.get(metric, [])])
        if mean is not None:
            means[scene["scene_id"]] = mean
    return means


def comparison_table(report_a: dict, report_b: dict, metrics: tuple[str, ...], metrics_b: tuple[str, ...] | None = None) -> str:
    """metrics_b: B's metric paired with each of A's `metrics` (None: the same ones)."""
    metrics_b = metrics if metrics_b is None else metrics_b
    if len(metrics_b) != len(metrics):
        raise ValueError(f"--metrics-b names {len(metrics_b)} metrics for the {len(metrics)} of --metrics")
    lines = ["| metric | scenes | A | B | B - A (standard error) | scenes B > A |", "| --- | --- | --- | --- | --- | --- |"]
    for metric, metric_b in zip(metrics, metrics_b):
        result = paired_difference(scene_means(report_a, metric), scene_means(report_b, metric_b))
        if result is None:
            continue
        n, mean_a, mean_b, diff, error, higher = result
        name = metric if metric_b == metric else f"{metric} / {metric_b}"
        lines.append(f"| {name} | {n} | {mean_a:.3f} | {mean_b:.3f} | {diff:+.3f} ({error:.3f}) | {higher} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("report_a", type=Path)
    parser.add_argument("report_b", type=Path)
    parser.add_argument("--metrics", nargs="+", default=list(DEFAULT_METRICS))
    parser.add_argument("--metrics-b", nargs="+", default=None, help="B's metrics, one for each of --metrics (default: the same)")
    args = parser.parse_args()
    reports = [json.loads(path.read_text()) for path in (args.report_a, args.report_b)]
    print(comparison_table(*reports, tuple(args.metrics), None if args.metrics_b is None else tuple(args.metrics_b)))


if __name__ == "__main__":
    main()
