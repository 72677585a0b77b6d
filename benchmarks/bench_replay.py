"""Replay overhead: what `slotlifter replay` adds to the time the perception pipeline takes.

Records a simulated bag (default 200 frame sets, 4 cameras), replays it as fast as possible and
splits the run's wall time into the pipeline's calls (`Perception.process`, timed inside the
same run) and everything else (bag reading, image decoding, sync, message conversion, writing
the segmented result bag). Target: overhead <= 5 % of the pipeline time. Writes
benchmarks/results/bench_replay.md.

    python benchmarks/bench_replay.py [--frame-sets 200] [--width 64] [--checkpoint models/X.pt]

Without --checkpoint (and no models/*.pt), the pipeline is a randomly initialised model of the
tabletop-small preset: its speed is the trained model's, its results are meaningless, and the
overhead (replay's own work) does not depend on them.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results" / "bench_replay.md"
TARGET_OVERHEAD = 0.05


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frame-sets", type=int, default=200)
    parser.add_argument("--width", type=int, default=64, help="recorded image width (square images)")
    parser.add_argument("--rig", type=Path, default=REPO / "calibration" / "rigs" / "sim-tabletop-4cam.yaml")
    parser.add_argument("--checkpoint", type=Path, default=None, help="default: the first models/*.pt, else an untrained tabletop-small")
    parser.add_argument("--tiny", action="store_true", help="untrained model far smaller and faster than any real one: the harshest overhead test")
    parser.add_argument("--render-size", type=int, default=None, help="mask render resolution (default: the pipeline's)")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)

    import torch

    from slotlifter_node.geometry.rig import load_rig
    from slotlifter_node.replay import ReplayOptions, inspect_bag, replay
    from slotlifter_sim.record import RecordConfig, record

    torch.set_num_threads(2)
    rig = load_rig(args.rig)
    perception, model_note = _perception(args.checkpoint, rig, args.tiny, args.render_size)
    with tempfile.TemporaryDirectory() as scratch:
        bag = Path(scratch) / "bench_input"
        defaults = RecordConfig(out=bag)
        started = time.perf_counter()
        record(rig, RecordConfig(out=bag, frame_sets=args.frame_sets, live=_live(defaults.live, args.width)))
        record_s = time.perf_counter() - started
        options = ReplayOptions(bag=bag, topics=inspect_bag(bag).proposal, rig=rig, out=Path(scratch) / "bench_output")
        summary = replay(options, perception)
        output_mb = sum(f.stat().st_size for f in options.out.iterdir()) / 1e6

    overhead = summary.overhead
    verdict = "PASS" if overhead <= TARGET_OVERHEAD else "FAIL"
    table = "\n".join([
        "# Replay overhead",
        "",
        f"Command: `python benchmarks/bench_replay.py {' '.join(argv if argv is not None else sys.argv[1:])}`",
        f"Machine: {platform.processor() or platform.machine()}, torch threads 2, {platform.python_version()}; model: {model_note}",
        f"Input: `sim record`, {args.frame_sets} frame sets x {len(rig.cameras)} cameras, {args.width}x{args.width} rgb8, mcap "
        f"(recorded in {record_s:.1f} s); output: mcap split bag, {output_mb:.1f} MB",
        "",
        "| frame sets processed | wall time (s) | pipeline (s) | replay's own (s) | overhead | target | result |",
        "|---:|---:|---:|---:|---:|---:|:---:|",
        f"| {summary.processed}/{summary.found} | {summary.total_s:.1f} | {summary.pipeline_s:.1f} | "
        f"{summary.total_s - summary.pipeline_s - summary.waiting_s:.2f} | {overhead * 100:.2f} % | <= {TARGET_OVERHEAD * 100:.0f} % | {verdict} |",
        "",
        "Pipeline = the `Perception.process` calls, timed inside the same run; replay's own = everything else",
        "(bag reading, image decoding, synchronisation, result messages, segmented bag writing).",
        "",
    ])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(table)
    print(table)
    return 0 if verdict == "PASS" else 1


def _live(defaults, width: int):
    from dataclasses import replace

    return replace(defaults, width=width)


# a model that does almost nothing, so that replay's own time weighs as much as it ever can
TINY_OVERRIDES = {
    "model": {"encoder": {"feature_dim": 8, "stem_width": 8, "stage_widths": [8, 8, 8], "stage_blocks": [1, 1, 1]},
              "slot_attention": {"num_slots": 3, "slot_dim": 16}, "lifting": {"point_dim": 16},
              "decoder": {"colour_hidden": 8}, "sampling": {"num_points": 4}},
    "data": {"image_size": [32, 32], "target_size": None},
}


def _perception(checkpoint: Path | None, rig, tiny: bool, render_size: int | None):
    from dataclasses import replace

    import torch

    from slotlifter_node.model.presets import load_preset
    from slotlifter_node.model.slotlifter import SlotLifter
    from slotlifter_node.perception.pipeline import Perception, PerceptionConfig
    from slotlifter_node.training.checkpoint import load_checkpoint

    config = PerceptionConfig() if render_size is None else replace(PerceptionConfig(), render_size=(render_size, render_size))
    shipped = sorted((REPO / "models").glob("*.pt"))
    checkpoint = checkpoint or (shipped[0] if shipped and not tiny else None)
    if checkpoint is not None:
        model, preset, _ = load_checkpoint(checkpoint)
        return Perception(model, preset, config, rig), f"checkpoint {checkpoint.name}"
    torch.manual_seed(0)
    preset = load_preset("tabletop-small", TINY_OVERRIDES if tiny else None)
    note = "UNTRAINED " + ("tiny (tabletop-small shrunk, TINY_OVERRIDES)" if tiny else "tabletop-small") + " (random init): speed only"
    return Perception(SlotLifter(preset.model), preset, config, rig), note


if __name__ == "__main__":
    sys.exit(main())
