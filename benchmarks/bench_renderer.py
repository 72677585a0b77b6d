"""Renderer speed: views per second at 64x64 and 128x128, on one core and with 2 worker processes.

Each process renders the 4 cameras of the training rig (sim-tabletop-4cam) for a run of
scenes, with shadows and highlights as in data generation; the Embree scene is built once per
scene and counts towards the time (a data set builds one per scene too). With --dataset it also
times `generate_dataset` (4 rig views + 4 novel views per scene, 2 workers, written to disk)
and extrapolates to 1000 scenes. Targets: >= 100 views/s at 64x64, >= 15 views/s at 128x128
on 2 cores. Writes benchmarks/results/bench_renderer.md.

    python benchmarks/bench_renderer.py [--scenes 40] [--dataset-scenes 100]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import platform
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RIG = REPO / "calibration" / "rigs" / "sim-tabletop-4cam.yaml"
RESULTS = REPO / "benchmarks" / "results" / "bench_renderer.md"
TARGETS = {64: 100.0, 128: 15.0}


def render_scenes(task: tuple[int, int, int]) -> float:
    """Views/s of one process rendering `count` scenes from `first_seed` through the rig at `size`."""
    from slotlifter_node.geometry.rig import load_rig
    from slotlifter_sim.renderer import SceneRenderer
    from slotlifter_sim.scenes import make_scene

    size, first_seed, count = task
    cameras = load_rig(RIG).resized(size, size).cameras
    scenes = [make_scene(seed) for seed in range(first_seed, first_seed + count)]  # layout: not timed
    start = time.perf_counter()
    for scene in scenes:
        renderer = SceneRenderer(scene)
        for camera in cameras:
            renderer.render(camera)
    return count * len(cameras) / (time.perf_counter() - start)


def views_per_second(size: int, scenes: int, processes: int) -> float:
    """Summed throughput of `processes` processes rendering at the same time."""
    tasks = [(size, p * scenes, scenes) for p in range(processes)]
    with multiprocessing.get_context("fork").Pool(processes) as pool:
        return sum(pool.map(render_scenes, tasks))


def dataset_seconds(scenes: int) -> float:
    from slotlifter_sim.config import GenerateConfig
    from slotlifter_sim.generate import generate_dataset

    config = GenerateConfig(rig_path=str(RIG), scenes=scenes, size=64, seed=0, views_per_scene=(4, 4), novel_views=4, workers=2)
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        generate_dataset(config, out, progress=False)
        return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=40, help="scenes per process and size (4 views each)")
    parser.add_argument("--dataset-scenes", type=int, default=100, help="scenes for the data set timing (0 = skip)")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)

    rows = []
    for size, target in TARGETS.items():
        single = views_per_second(size, args.scenes, 1)
        double = views_per_second(size, args.scenes, 2)
        rows.append(f"| {size}x{size} | {single:.0f} | {double:.0f} | {target:.0f} | {'yes' if double >= target else 'NO'} |")
        print(rows[-1])
    lines = [
        "# Renderer speed (`python benchmarks/bench_renderer.py`)",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs, load average {os.getloadavg()[0]:.1f} "
        "when measured (other jobs share the CPUs: a load above the CPU count slows every number here); "
        f"rig sim-tabletop-4cam, {args.scenes} scenes x 4 views per process and size, shadows and highlights on, "
        "Embree scene built once per scene (counted), scene layout (collision checks) not counted.",
        "",
        "| image | views/s, 1 process | views/s, 2 processes | target (2 cores) | met |",
        "|---|---|---|---|---|",
        *rows,
    ]
    if args.dataset_scenes:
        seconds = dataset_seconds(args.dataset_scenes)
        per_1000 = seconds / args.dataset_scenes * 1000
        lines += [
            "",
            f"Data set generation at 64x64, 4 rig + 4 novel views per scene, 2 workers, PNGs written: "
            f"{args.dataset_scenes} scenes in {seconds:.1f} s, extrapolated {per_1000 / 60:.1f} min per 1000 scenes (target < 15 min).",
        ]
        print(lines[-1])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
