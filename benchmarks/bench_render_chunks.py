"""Render time per 4-camera frame set against `PerceptionConfig.chunk_size` (rays per model call).

    python benchmarks/bench_render_chunks.py [--chunk-sizes 512 1024 2048 4096 8192] [--repeats 3]

Big chunks amortise Python overhead but their intermediate tensors ([rays x points, 4 x 64]
in the decoder's feed-forward layers) leave the CPU caches; this measures where the balance
lies on this machine, for the default sampling in both precisions. Same held-out frame set and
trained checkpoint as `perception_quality.py`. Writes `benchmarks/results/bench_render_chunks.md`.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from perception_quality import ROOT, held_out_frame_set, load_model  # noqa: E402

from slotlifter_node.cpu_runtime import configure_cpu_runtime  # noqa: E402
from slotlifter_node.geometry.rig import load_rig  # noqa: E402
from slotlifter_node.perception import Perception, PerceptionConfig  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, default=ROOT / "models" / "slotlifter-tabletop.pt")
    parser.add_argument("--rig", type=Path, default=ROOT / "calibration" / "rigs" / "sim-tabletop-4cam.yaml")
    parser.add_argument("--render-size", type=int, default=64)
    parser.add_argument("--chunk-sizes", type=int, nargs="+", default=[512, 1024, 2048, 4096, 8192])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "bench_render_chunks.md")
    args = parser.parse_args(argv)
    configure_cpu_runtime()
    model, preset, _ = load_model(args.checkpoint)
    rig = load_rig(args.rig).resized(128, 128)
    frame_set, _ = held_out_frame_set(0, rig)
    base = PerceptionConfig(render_size=(args.render_size, args.render_size))
    rows = []
    for precision in ("float32", "bfloat16"):
        for chunk in args.chunk_sizes:
            perception = Perception(model, preset, dataclasses.replace(base, chunk_size=chunk, precision=precision), rig)
            times = [perception.process(frame_set).timings["render"] for _ in range(args.repeats + 1)][1:]
            rows.append(f"| {precision} | {chunk} | {statistics.median(times):.3f} | {min(times):.3f} |")
            print(rows[-1], flush=True)
    command = " ".join(["python benchmarks/bench_render_chunks.py", *(sys.argv[1:] if argv is None else argv)])
    report = "\n".join([
        "# Render time against chunk size", "", f"Made by: `{command}`", "",
        f"Default sampling (table skip), {args.render_size}x{args.render_size} render, 4 cameras, {torch.get_num_threads()} threads, "
        f"median and best of {args.repeats} after one warm-up, seconds.", "",
        "| precision | chunk (rays) | render median | render best |", "| --- | --- | --- | --- |", *rows,
    ]) + "\n"
    args.out.write_text(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
