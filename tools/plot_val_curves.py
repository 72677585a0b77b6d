"""Val curves of training runs as one PNG (OpenCV drawing: no plotting library needed).

    python tools/plot_val_curves.py --metric fg_ari --out curve.png \
        "guided, depth loss=models/slotlifter-tabletop.run/metrics.jsonl" "no depth loss=other/metrics.jsonl"

Each argument is LABEL=PATH to a run's metrics.jsonl (a row per validation). With --table the same
values are printed as a Markdown table, a row per validation step, a column per run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np

WIDTH, HEIGHT, MARGIN, LEGEND = 960, 420, 60, 240
COLOURS = [(200, 80, 30), (40, 140, 40), (30, 30, 200), (150, 40, 150), (20, 150, 200)]  # BGR


def read_curve(path: Path, metric: str) -> tuple[np.ndarray, np.ndarray]:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    rows = [row for row in rows if row.get(metric) is not None]
    return np.array([row["step"] for row in rows], float), np.array([row[metric] for row in rows], float)


def plot(curves: dict[str, tuple[np.ndarray, np.ndarray]], metric: str) -> np.ndarray:
    image = np.full((HEIGHT, WIDTH, 3), 255, np.uint8)
    max_step = max(steps.max() for steps, _ in curves.values())
    low = min(0.0, min(values.min() for _, values in curves.values()))
    high = max(values.max() for _, values in curves.values()) * 1.1 or 1.0

    def to_pixel(step: float, value: float) -> tuple[int, int]:
        x = MARGIN + (WIDTH - LEGEND - 2 * MARGIN) * step / max_step
        y = HEIGHT - MARGIN - (HEIGHT - 2 * MARGIN) * (value - low) / (high - low)
        return int(round(x)), int(round(y))

    cv2.rectangle(image, to_pixel(0, low), to_pixel(max_step, high), (0, 0, 0), 1)
    for fraction in (0.0, 0.5, 1.0):
        value = low + fraction * (high - low)
        cv2.putText(image, f"{value:.2f}", (5, to_pixel(0, value)[1] + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
        step = fraction * max_step
        cv2.putText(image, f"{step:.0f}", (to_pixel(step, low)[0] - 15, HEIGHT - MARGIN + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
    cv2.putText(image, f"val {metric} against training step", (MARGIN, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1)
    for index, (label, (steps, values)) in enumerate(curves.items()):
        colour = COLOURS[index % len(COLOURS)]
        points = np.array([to_pixel(s, v) for s, v in zip(steps, values)], np.int32)
        cv2.polylines(image, [points], False, colour, 2, cv2.LINE_AA)
        for point in points:
            cv2.circle(image, tuple(int(c) for c in point), 3, colour, -1)
        cv2.putText(image, label, (WIDTH - LEGEND, MARGIN + 20 + 18 * index), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1)
    return image


def markdown_table(curves: dict[str, tuple[np.ndarray, np.ndarray]], metric: str) -> str:
    """A row per step any run validated at; '-' where a run has no value there."""
    steps = sorted({float(step) for run_steps, _ in curves.values() for step in run_steps})
    lines = [f"| {metric} at step | " + " | ".join(curves) + " |", "| --- " * (len(curves) + 1) + "|"]
    for step in steps:
        cells = []
        for run_steps, values in curves.values():
            hits = values[run_steps == step]
            cells.append(f"{hits[-1]:.3f}" if hits.size else "-")
        lines.append(f"| {step:.0f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="LABEL=PATH to a metrics.jsonl")
    parser.add_argument("--metric", default="fg_ari")
    parser.add_argument("--out", type=Path, help="the PNG to write")
    parser.add_argument("--table", action="store_true", help="print the values as a Markdown table")
    args = parser.parse_args()
    if args.out is None and not args.table:
        parser.error("nothing to do: give --out, --table or both")
    curves = {}
    for run in args.runs:
        label, _, path = run.partition("=")
        if not path:
            parser.error(f"{run!r}: expected LABEL=PATH")
        curves[label] = read_curve(Path(path), args.metric)
    if args.out is not None:
        cv2.imwrite(str(args.out), plot(curves, args.metric))
        print(f"wrote {args.out}")
    if args.table:
        print(markdown_table(curves, args.metric))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
