"""SlotLifter speed: median time of one training step and of rendering one full view.

Training step: encode the preset's scene batch, render its ray batch, MSE, backward, gradient
clip, Lion step (the preset's lr and weight decay, schedules at step 0 values). Full view: encode
4 source views and render every pixel of one view in chunks, in eval mode without gradient.
A preset whose lifting takes a single view (the uORF-data presets) is rendered with its
multi-view lifting ('mean_var') for the 4-view row; the layer that changes is one Linear.
CPU always, CUDA where present. Other jobs may share the machine: the load average is recorded.
Writes benchmarks/results/bench_model.md and prints it.

    python benchmarks/bench_model.py [--presets tabletop-small clevr567] [--repeats N] [--chunk 4096]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import torch
from lion_pytorch import Lion
from tqdm import tqdm

from slotlifter_node.cli.model_info import synthetic_rays, synthetic_source
from slotlifter_node.cpu_runtime import OPT_OUT_VARIABLE, configure_cpu_runtime
from slotlifter_node.geometry.rays import camera_grid_rays
from slotlifter_node.model.presets import load_preset
from slotlifter_node.model.slotlifter import SlotLifter
from slotlifter_node.types import Rays

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "bench_model.md"
RENDER_VIEWS = 4
# a clevr567 training step is ~100 s on 2 CPU cores: there it is timed once, without warm-up
# (first-call overheads are small against 100 s), unless --repeats is given
HEAVY_CPU_REPEATS = 1


def time_training_step(preset, device: torch.device, repeats: int, warm_up: bool) -> list[float]:
    torch.manual_seed(0)
    model = SlotLifter(preset.model).to(device).train()
    optimiser = Lion(model.parameters(), lr=preset.train.lr, weight_decay=preset.train.weight_decay)
    source = synthetic_source(preset, batch=preset.train.scene_batch).to(device)
    rays = synthetic_rays(preset, preset.train.scene_batch, preset.train.ray_batch).to(device)
    target = torch.rand(preset.train.scene_batch, preset.train.ray_batch, 3, device=device)

    def step() -> None:
        encoding = model.encode_scene(source, slot_noise=1.0)
        output = model.render_rays(encoding, rays, lift_keep_ratio=preset.train.lift_keep_start, background_box=preset.train.background_box)
        loss = (output.rgb - target).pow(2).mean()
        if output.coarse is not None:
            loss = 0.5 * (loss + (output.coarse.rgb - target).pow(2).mean())
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), preset.train.grad_clip)
        optimiser.step()

    return _timed(step, device, repeats, warm_up)


def time_full_view(preset, device: torch.device, repeats: int, chunk: int, warm_up: bool) -> list[float]:
    if preset.model.lifting.view_aggregation == "single":
        preset = load_preset(preset.name, {"model": {"lifting": {"view_aggregation": "mean_var"}}, "data": {"num_source_views": RENDER_VIEWS}})
    torch.manual_seed(0)
    model = SlotLifter(preset.model).to(device).eval()
    source = synthetic_source(preset, batch=1, num_views=RENDER_VIEWS).to(device)
    height, width = preset.data.image_size
    origins, directions = camera_grid_rays(source.intrinsics[:, 0], source.cam_to_world[:, 0], height, width)
    shape = origins.shape[:2]
    rays = Rays(origins, directions, torch.full(shape, preset.data.near, device=device), torch.full(shape, preset.data.far, device=device))

    def render() -> None:
        with torch.no_grad():
            model.render_rays(model.encode_scene(source), rays, chunk_size=chunk)

    return _timed(render, device, repeats, warm_up)


def _timed(call, device: torch.device, repeats: int, warm_up: bool) -> list[float]:
    if warm_up:
        call()  # allocator, kernels, lazy initialisation
    times = []
    for _ in range(repeats):
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        start = time.perf_counter()
        call()
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        times.append(time.perf_counter() - start)
    return times


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", nargs="+", default=["tabletop-small", "clevr567"])
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats after one warm-up (clevr567 on CPU: 1 unless given)")
    parser.add_argument("--chunk", type=int, default=4096, help="rays per render chunk")
    parser.add_argument("--output", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    repeats_given = "--repeats" in (argv if argv is not None else sys.argv[1:])

    keeps_memory = configure_cpu_runtime()
    devices = [torch.device("cpu")] + ([torch.device("cuda")] if torch.cuda.is_available() else [])
    rows = []
    jobs = [(name, device) for name in args.presets for device in devices]
    for name, device in tqdm(jobs, desc="bench_model"):
        preset = load_preset(name)
        heavy = device.type == "cpu" and name != "tabletop-small" and not repeats_given
        repeats = HEAVY_CPU_REPEATS if heavy else args.repeats
        train = time_training_step(preset, device, repeats, warm_up=not heavy)
        render = time_full_view(preset, device, repeats, args.chunk, warm_up=not heavy)
        rows.append((name, device, preset, repeats, not heavy, train, render))

    table = _markdown(rows, args, argv, keeps_memory)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(table)
    print(table)
    return 0


def _markdown(rows, args, argv, keeps_memory: bool) -> str:
    command = "python benchmarks/bench_model.py " + " ".join(argv if argv is not None else sys.argv[1:])
    cpu = platform.processor() or platform.machine()
    lines = [
        "# SlotLifter model speed",
        "",
        f"Command: `{command.strip()}`  ",
        f"torch {torch.__version__}, {torch.get_num_threads()} CPU threads ({cpu}, {os.cpu_count()} cores)"
        + (f", CUDA {torch.cuda.get_device_name(0)}" if torch.cuda.is_available() else ""),
        f"  \nglibc keeps freed memory (`slotlifter_node.cpu_runtime`; {OPT_OUT_VARIABLE}=0 turns it off): {'yes' if keeps_memory else 'no'}"
        f"  \nLoad average at the end (other jobs share this machine): {', '.join(f'{x:.1f}' for x in os.getloadavg())}",
        "",
        "| preset | device | train step: scenes x rays x points | train step median (s) | full view HxW, 4 source views, chunk | full view median (s) | repeats (warm-up) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, device, preset, repeats, warm_up, train, render in rows:
        points = f"{preset.model.num_points}" + (f"+{preset.model.num_fine_points}" if preset.model.num_fine_points else "")
        height, width = preset.data.image_size
        lines.append(
            f"| {name} | {device.type} | {preset.train.scene_batch} x {preset.train.ray_batch} x {points} | {statistics.median(train):.3f} "
            f"| {height}x{width}, {args.chunk} | {statistics.median(render):.3f} | {repeats} ({'1' if warm_up else 'none'}) |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
