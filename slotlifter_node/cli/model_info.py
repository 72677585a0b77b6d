"""`slotlifter model-info`: what a preset's model costs, measured on this machine's CPU.

Parameters per module; multiply-accumulates (torch's FlopCounterMode, MAC = FLOP / 2, matmuls
and convolutions) per ray-point and per frame set (encoder + slot attention, at the preset's
image size and number of source views); activation memory of a training step (the tensors
autograd saves for backward) and the peak of live tensors while rendering one full view.

Rendering cost is linear in the number of rays, so the ray part is measured on two small ray
counts and extrapolated; the scene encoding is measured at full size, one scene at a time.
"""

from __future__ import annotations

import argparse
import weakref
from dataclasses import dataclass

DEFAULT_CHUNK = 4096
# large enough that per-ray tensors, not image-sized transients, set the peak
_PROBE_RAYS = (64, 128)


@dataclass(frozen=True)
class ModelInfo:
    preset: str
    parameters: dict[str, int]
    """Per top-level module (and parameter) of SlotLifter, in registration order."""
    macs_per_ray_point: float
    """Render MACs per ray divided by the points the decoders evaluate per ray."""
    macs_per_frame_set: float
    """Encoder + slot attention of one scene with its source views."""
    train_activation_bytes: float
    """Saved-for-backward tensors of one training step at the preset's scene and ray batch."""
    render_view_bytes: float
    """Peak live tensors rendering one full view in chunks of `chunk_size` rays (encoding included)."""
    chunk_size: int


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("model-info", help="parameters, MACs and activation memory of a preset's model")
    target = parser.add_mutually_exclusive_group()
    target.add_argument("--preset", default="tabletop-small", help="preset name (default: tabletop-small)")
    target.add_argument("--all", action="store_true", help="every preset")
    parser.add_argument("--chunk", type=int, default=DEFAULT_CHUNK, help=f"rays per render chunk (default {DEFAULT_CHUNK})")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from slotlifter_node.cpu_runtime import configure_cpu_runtime
    from slotlifter_node.model.presets import PRESETS, PresetError

    configure_cpu_runtime()
    if not args.all and args.preset not in PRESETS:
        raise SystemExit(f"model-info: unknown preset {args.preset!r}; known: {', '.join(PRESETS)}")
    if args.chunk <= 0:
        raise SystemExit(f"model-info: --chunk must be positive, got {args.chunk}")
    names = list(PRESETS) if args.all else [args.preset]
    try:
        infos = [measure(name, args.chunk) for name in tqdm(names, desc="measuring", disable=len(names) == 1)]
    except PresetError as error:
        raise SystemExit(f"model-info: {error}") from None
    print(format_table(infos))
    return 0


def measure(preset_name: str, chunk_size: int = DEFAULT_CHUNK) -> ModelInfo:
    import torch

    from slotlifter_node.model.presets import load_preset
    from slotlifter_node.model.slotlifter import SlotLifter

    preset = load_preset(preset_name)
    torch.manual_seed(0)
    model = SlotLifter(preset.model)
    parameters = {name: sum(p.numel() for p in module.parameters()) for name, module in model.named_children()}
    parameters |= {name: p.numel() for name, p in model.named_parameters(recurse=False)}
    source = synthetic_source(preset, batch=1)

    model.eval()
    # FlopCounterMode's module tracking needs autograd on, so the counts run outside no_grad
    encode_macs, _ = _count_macs(lambda: model.encode_scene(source))
    with torch.no_grad():
        encoding = model.encode_scene(source)
    render_macs = [_count_macs(lambda r=r: model.render_rays(encoding, synthetic_rays(preset, 1, r)))[0] for r in _PROBE_RAYS]
    with torch.no_grad():
        target_height, target_width = preset.data.target_size or preset.data.image_size
        view_rays = target_height * target_width
        chunk = min(chunk_size, view_rays)
        render_peaks = [_peak_live_bytes(lambda r=r: model.render_rays(encoding, synthetic_rays(preset, 1, r))) for r in _PROBE_RAYS]
        encoding_bytes = sum(t.numel() * t.element_size() for t in (encoding.features, encoding.slots, encoding.attention, encoding.detail) if t is not None)
        outputs_bytes = view_rays * (3 + 1 + 1 + preset.model.num_slots) * 4  # the rendered view itself
        render_view_bytes = encoding_bytes + outputs_bytes + _at(chunk, _PROBE_RAYS, render_peaks)

    # the coarse pass evaluates P points; a fine pass P + P_fine more
    fine_points = preset.model.num_points + preset.model.num_fine_points if preset.model.num_fine_points else 0
    points_per_ray = preset.model.num_points + fine_points
    macs_per_ray = (render_macs[1] - render_macs[0]) / (_PROBE_RAYS[1] - _PROBE_RAYS[0])

    model.train()
    encode_saved = _saved_bytes(lambda: model.encode_scene(source, slot_noise=0.5))
    step_saved = [_saved_bytes(lambda r=r: model.render_rays(model.encode_scene(source, slot_noise=0.5), synthetic_rays(preset, 1, r), lift_keep_ratio=0.5)) for r in _PROBE_RAYS]
    per_ray_saved = (step_saved[1] - step_saved[0]) / (_PROBE_RAYS[1] - _PROBE_RAYS[0])
    train_bytes = preset.train.scene_batch * (encode_saved + preset.train.ray_batch * per_ray_saved)
    return ModelInfo(
        preset=preset_name,
        parameters=parameters,
        macs_per_ray_point=macs_per_ray / points_per_ray,
        macs_per_frame_set=encode_macs,
        train_activation_bytes=train_bytes,
        render_view_bytes=render_view_bytes,
        chunk_size=chunk,
    )


def format_table(infos: list[ModelInfo]) -> str:
    modules = list(dict.fromkeys(name for info in infos for name in info.parameters))
    header = ["preset", *modules, "params total", "MAC/ray-point", "GMAC/frame set", "train act. GB", "render view GB (chunk)"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for info in infos:
        counts = [f"{info.parameters.get(name, 0):,}" for name in modules]
        total = sum(info.parameters.values())
        lines.append(
            "| "
            + " | ".join(
                [
                    info.preset,
                    *counts,
                    f"{total:,}",
                    f"{info.macs_per_ray_point / 1e3:.1f} k",
                    f"{info.macs_per_frame_set / 1e9:.2f}",
                    f"{info.train_activation_bytes / 1e9:.2f}",
                    f"{info.render_view_bytes / 1e9:.3f} ({info.chunk_size})",
                ]
            )
            + " |"
        )
    return "\n".join(lines)


def _at(rays: int, probes: tuple[int, int], values: list[float]) -> float:
    """Linear extrapolation of a cost measured at two ray counts."""
    slope = (values[1] - values[0]) / (probes[1] - probes[0])
    return values[0] + slope * (rays - probes[0])


def _count_macs(call):
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False)
    with counter:
        result = call()
    return counter.get_total_flops() / 2, result


def _saved_bytes(call) -> float:
    """Bytes of the distinct storages autograd saves for backward while `call` runs."""
    import torch

    storages: dict[int, int] = {}

    def pack(tensor):
        storage = tensor.untyped_storage()
        storages[storage.data_ptr()] = storage.nbytes()
        return tensor

    with torch.autograd.graph.saved_tensors_hooks(pack, lambda tensor: tensor):
        call()
    return float(sum(storages.values()))


def _peak_live_bytes(call) -> float:
    """Peak bytes of tensor storages created while `call` runs and still referenced (CPU has no
    allocator statistics, so every op's outputs are tracked until their last tensor dies)."""
    from torch.utils._python_dispatch import TorchDispatchMode
    from torch.utils._pytree import tree_leaves

    import torch

    references: dict[int, int] = {}
    sizes: dict[int, int] = {}
    state = {"live": 0, "peak": 0}

    def release(pointer: int) -> None:
        references[pointer] -= 1
        if references[pointer] == 0:
            state["live"] -= sizes.pop(pointer)
            del references[pointer]

    class Tracker(TorchDispatchMode):
        def __torch_dispatch__(self, func, types, args=(), kwargs=None):
            out = func(*args, **(kwargs or {}))
            for tensor in tree_leaves(out):
                if isinstance(tensor, torch.Tensor):
                    storage = tensor.untyped_storage()
                    pointer = storage.data_ptr()
                    if pointer not in references:
                        references[pointer], sizes[pointer] = 0, storage.nbytes()
                        state["live"] += sizes[pointer]
                        state["peak"] = max(state["peak"], state["live"])
                    references[pointer] += 1
                    weakref.finalize(tensor, release, pointer)
            return out

    with Tracker():
        result = call()
    del result
    return float(state["peak"])


def synthetic_source(preset, batch: int, num_views: int | None = None):
    """Random images seen by cameras on a ring around the origin (content does not change the
    cost); `num_views` defaults to the preset's number of source views."""
    import torch

    from slotlifter_node.types import SourceViews

    views, (height, width) = num_views or preset.data.num_source_views, preset.data.image_size
    angles = torch.arange(views) * (2 * torch.pi / views)
    poses = torch.eye(4).repeat(views, 1, 1)
    distance = 0.5 * (preset.data.near + preset.data.far)
    for index, angle in enumerate(angles):
        # camera on the ring, optical axis towards the origin, y down = world -z
        forward = -torch.stack([torch.cos(angle), torch.sin(angle), torch.tensor(0.0)])
        down = torch.tensor([0.0, 0.0, -1.0])
        right = torch.linalg.cross(down, forward)
        poses[index, :3, :3] = torch.stack([right, down, forward], dim=1)
        poses[index, :3, 3] = -forward * distance
    intrinsics = torch.tensor([[float(width), 0.0, width / 2], [0.0, float(width), height / 2], [0.0, 0.0, 1.0]])
    return SourceViews(
        images=torch.rand(batch, views, 3, height, width),
        intrinsics=intrinsics.expand(batch, views, 3, 3).clone(),
        cam_to_world=poses.expand(batch, -1, -1, -1).clone(),
        view_mask=torch.ones(batch, views, dtype=torch.bool),
    )


def synthetic_rays(preset, batch: int, count: int):
    """Rays from a point on the ring through the origin's neighbourhood."""
    import torch

    from slotlifter_node.types import Rays

    generator = torch.Generator().manual_seed(count)
    distance = 0.5 * (preset.data.near + preset.data.far)
    origins = torch.tensor([distance, 0.0, 0.0]).expand(batch, count, 3).clone()
    directions = torch.nn.functional.normalize(-origins + 0.3 * torch.randn(batch, count, 3, generator=generator), dim=-1)
    return Rays(origins, directions, torch.full((batch, count), preset.data.near), torch.full((batch, count), preset.data.far))
