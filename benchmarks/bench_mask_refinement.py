"""Time `refine_probabilities` (perception.mask_refinement) for one 4-camera frame set.

    python benchmarks/bench_mask_refinement.py [--sizes 64 128] [--cameras 4] [--slots 9] [--repeats 5]

Random probabilities and images: the cost depends on the sizes and the settings, not on the
values. Median of the repeats after one warm-up call, with torch's default threads. Writes
benchmarks/results/bench_mask_refinement.md.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import torch

from slotlifter_node.perception.mask_refinement import (
    MaskRefinement,
    refine_probabilities,
)

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "bench_mask_refinement.md"


def time_refinement(size: int, cameras: int, slots: int, repeats: int, refinement: MaskRefinement) -> float:
    """Median seconds of one refine_probabilities call on [cameras, slots, size, size]."""
    probs = torch.softmax(torch.randn(cameras, slots, size, size), dim=1)
    image = torch.rand(cameras, 3, size, size)
    refine_probabilities(probs, image, refinement)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        refine_probabilities(probs, image, refinement)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 128], help="square image sizes")
    parser.add_argument("--cameras", type=int, default=4)
    parser.add_argument("--slots", type=int, default=9, help="channels: the shipped model's 8 object slots + background")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    refinement = MaskRefinement()
    command = " ".join(["python benchmarks/bench_mask_refinement.py", *(sys.argv[1:] if argv is None else argv)])
    lines = [
        "# Mask refinement cost", "", f"Made by: `{command}`", "",
        (f"{args.cameras} cameras, {args.slots} channels, default settings ({refinement}), {torch.get_num_threads()} threads; "
         f"median of {args.repeats} calls."), "",
        "| image size | seconds per frame set |", "| --- | --- |",
    ]
    for size in args.sizes:
        lines.append(f"| {size}x{size} | {time_refinement(size, args.cameras, args.slots, args.repeats, refinement):.3f} |")
    report = "\n".join(lines) + "\n"
    print(report)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
