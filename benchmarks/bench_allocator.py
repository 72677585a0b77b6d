"""What glibc keeping freed memory (`slotlifter_node.cpu_runtime`) buys: the same work with the
setting on and off, in fresh child processes, interleaved.

    python benchmarks/bench_allocator.py [--rounds 3] [--views 4] [--frame-sets 12]

Two jobs, each timed in its own process per round and setting: rendering full views of the
shipped checkpoint at 64 samples per ray (what `slotlifter eval` and pseudo-labelling do; the
views of val scene 0, 2 threads) with the page faults and resident memory it ends with, and the
pipeline's default frame set (4 cameras at 128x128, 64x64 render; the median of the second half
of `--frame-sets` runs over 4 held-out scenes, so the process has run a while). Writes
benchmarks/results/bench_allocator.md.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "bench_allocator.md"
CHECKPOINT = ROOT / "models" / "slotlifter-tabletop.pt"


def render_views(views: int) -> dict:
    """In the child: seconds and page faults to render `views` full views, and resident MB after."""
    import resource
    import time

    import torch

    from slotlifter_node.cpu_runtime import configure_cpu_runtime
    from slotlifter_node.data.datasets import SceneRayDataset, open_scenes
    from slotlifter_node.training.checkpoint import load_checkpoint
    from slotlifter_node.training.evaluate import render_view

    keeps = configure_cpu_runtime()
    model, preset, _ = load_checkpoint(CHECKPOINT, map_location="cpu")
    model = model.with_points_per_ray(64).eval()
    dataset = SceneRayDataset(open_scenes(ROOT / "data" / "tabletop-64", "val", num_source_views=preset.data.num_source_views), preset.data, ray_batch=1)
    scene = dataset.full_scene(0)
    faults_before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    start = time.perf_counter()
    with torch.no_grad():
        encoding = model.encode_scene(scene.source.batched())
        for index in range(views):
            render_view(model, encoding, scene.views[index % len(scene.views)], dataset.near, dataset.far, 4096)
    return {"keeps": keeps, "seconds": time.perf_counter() - start,
            "faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults_before, "resident_mb": _resident_mb()}


def pipeline_frame_sets(frame_sets: int) -> dict:
    """In the child: the median seconds of the second half of `frame_sets` default-pipeline runs."""
    import time

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from perception_quality import held_out_frame_set

    from slotlifter_node.cpu_runtime import configure_cpu_runtime
    from slotlifter_node.geometry.rig import load_rig
    from slotlifter_node.perception import Perception

    keeps = configure_cpu_runtime()
    rig = load_rig(ROOT / "calibration" / "rigs" / "sim-tabletop-4cam.yaml").resized(128, 128)
    perception = Perception.from_checkpoint(CHECKPOINT, rig)
    inputs = [held_out_frame_set(index, rig)[0] for index in range(4)]
    seconds = []
    for index in range(frame_sets):
        start = time.perf_counter()
        perception.process(inputs[index % len(inputs)])
        seconds.append(time.perf_counter() - start)
    return {"keeps": keeps, "seconds": statistics.median(seconds[frame_sets // 2:]), "resident_mb": _resident_mb()}


def _resident_mb() -> float:
    return int(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


JOBS = {"render": render_views, "pipeline": pipeline_frame_sets}


def run_child(job: str, amount: int, keep: bool) -> dict:
    env = {**os.environ, "SLOTLIFTER_KEEP_FREED_MEMORY": "1" if keep else "0"}
    result = subprocess.run([sys.executable, __file__, "--child", job, str(amount)], env=env, capture_output=True, text=True, check=True)
    return json.loads(result.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--views", type=int, default=4, help="full views rendered per render run")
    parser.add_argument("--frame-sets", type=int, default=12, help="frame sets processed per pipeline run")
    parser.add_argument("--output", type=Path, default=RESULTS)
    parser.add_argument("--child", nargs=2, metavar=("JOB", "AMOUNT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(JOBS[args.child[0]](int(args.child[1]))))
        return 0
    runs = {(job, keep): [] for job in JOBS for keep in (False, True)}
    for _ in range(args.rounds):
        for job, amount in (("render", args.views), ("pipeline", args.frame_sets)):
            for keep in (False, True):
                runs[(job, keep)].append(run_child(job, amount, keep))
                print(job, keep, runs[(job, keep)][-1], file=sys.stderr)
    report = _markdown(runs, args)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(report)
    print(report)
    return 0


def _markdown(runs: dict, args) -> str:
    def cell(values: list[float], digits: int) -> str:
        return " / ".join(f"{value:.{digits}f}" for value in values)

    lines = [
        "# glibc keeping freed memory: the same work with and without",
        "",
        f"Command: `python benchmarks/bench_allocator.py --rounds {args.rounds} --views {args.views} --frame-sets {args.frame_sets}`  ",
        f"One fresh process per run, runs interleaved; {os.cpu_count()} cores; other jobs may share the machine.",
        "",
        "| job | glibc keeps freed memory | seconds (each round) | page faults | resident MB at the end |",
        "| --- | --- | --- | --- | --- |",
    ]
    for (job, keep), results in runs.items():
        if not any(result["keeps"] == keep for result in results):
            continue  # the setting could not be made here (not glibc, or MALLOC_* set)
        what = f"render {args.views} full views, 64 samples" if job == "render" else f"pipeline frame set, median of the last {args.frame_sets - args.frame_sets // 2}"
        faults = cell([result["faults"] for result in results], 0) if job == "render" else "-"
        lines.append(f"| {what} | {'yes' if keep else 'no'} | {cell([r['seconds'] for r in results], 2)} | {faults} | {cell([r['resident_mb'] for r in results], 0)} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
