"""`slotlifter train`: the training loop, plain and top to bottom (spec section 4).

Per step t: draw this step's scenes and rays, compute the annealed values of step t (learning
rate, slot noise, lift keep-ratio, locality box), render the rays, MSE on their colours (coarse
and fine averaged; optionally a depth term), clip the gradient, take a Lion step. Every
`val_every` steps the main process validates and logs; every `checkpoint_every` steps, on
SIGINT/SIGTERM and at the end it writes a checkpoint that `--resume` continues from exactly.

Run folder: config.yaml (the resolved preset), metrics.jsonl (a row per validation),
tensorboard/, checkpoints/step_NNNNNNN.pt (the last few) and checkpoints/best.pt (best val FG-ARI).

A run whose rendered density stays zero on every training ray stops with DeadDensityError
instead of training on for hours: see `check_density`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from pathlib import Path

import torch
import torch.nn.functional as F
import yaml
from torch import Tensor, nn
from torch.nn.parallel import DistributedDataParallel

from slotlifter_node.config import Preset, TrainConfig
from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.data.datasets import (
    Batch,
    SceneRayDataset,
    SceneSource,
    SceneSubset,
    make_collate,
    open_scenes,
)
from slotlifter_node.data.pseudo_label_files import INFO_FILE, label_path
from slotlifter_node.model.presets import PresetError, load_preset, preset_to_dict, with_overrides
from slotlifter_node.model.slotlifter import SlotLifter
from slotlifter_node.precision import autocast
from slotlifter_node.stop_request import StopRequest
from slotlifter_node.training import checkpoint as ckpt
from slotlifter_node.training.distributed import (
    DistributedContext,
    StepBatchSampler,
    any_rank,
    init_distributed,
    mean_over_ranks,
    shutdown_distributed,
)
from slotlifter_node.training.monitor import RunMonitor, StepLosses
from slotlifter_node.training.optim import build_optimizer, set_learning_rate
from slotlifter_node.training.pseudo_labels import pseudo_label_loss, token_pseudo_labels
from slotlifter_node.training.schedules import StepSchedule, schedule_at
from slotlifter_node.training.slot_guidance import (
    attention_distill_loss,
    render_guidance_loss,
    slot_guidance_loss,
    surface_attention,
)
from slotlifter_node.types import LocalityBox, RenderOutput

RAY_ROLES = {"all": ("source", "novel"), "source": ("source",), "novel": ("novel",)}

# The density is a ReLU of the decoder's slot logits (spec Eq. 4): once every logit is negative,
# no gradient reaches them and nothing renders again. The tabletop recipe from random weights did
# that by step 175 and stayed so to step 1300 (models/slotlifter-tabletop.md, session 48); live
# runs render some opacity on every step, so this many steps in a row of none means a dead run.
DEAD_DENSITY_STEPS = 100


class DeadDensityError(RuntimeError):
    """The rendered density has been zero on every training ray for DEAD_DENSITY_STEPS steps."""


@dataclass(frozen=True)
class TrainOptions:
    """The command line of `slotlifter train`."""

    preset: str
    data: Path
    out: Path
    resume: bool = False
    steps: int | None = None
    """Overrides train.max_steps (e.g. to extend a finished run with --resume)."""
    config: Path | tuple[Path, ...] | None = None
    """YAML file(s) of nested preset overrides, e.g. {train: {lr: 1.0e-4}}, applied in order: a
    later file wins where two set the same field (a stage's recipe, then a change tried on every stage)."""
    device: str = "cpu"
    compile: bool = False
    workers: int = 0
    """DataLoader worker processes (0 = load in the training process)."""
    init_from: Path | None = None
    """A checkpoint whose weights start a new run (fresh optimiser and schedule)."""
    pseudo_labels: Path | None = None
    """A pseudo-label folder (`slotlifter pseudo-labels`) for train.pseudo_label_weight."""


def train(options: TrainOptions) -> int:
    """Run (or resume) training; returns the number of steps done when it stopped."""
    context = init_distributed(options.device)
    if context.device.type == "cpu":
        configure_cpu_runtime()
    try:
        return _train(options, context)
    finally:
        shutdown_distributed()


def _train(options: TrainOptions, context: DistributedContext) -> int:
    preset = _resolve_preset(options)
    train_cfg = preset.train
    model, optimizer, step = _model_and_optimizer(options, preset, context)
    loader = _train_loader(options, preset, context, step)
    render_step = _wrap(model, context, options.compile)
    monitor = _monitor(options, preset, context, step)
    dead_steps = 0
    with StopRequest("saving a checkpoint after this step") as stop:
        for batch in loader:
            schedule = schedule_at(step, train_cfg)
            set_learning_rate(optimizer, schedule.lr)
            batch = batch.to(context.device)
            with _autocast(context.device):
                output, attention = render_step(_encoder_view(batch, model, train_cfg), schedule)
            loss, colour_loss, depth_loss = training_loss(output, batch, train_cfg.depth_loss_weight, train_cfg.colour_loss_weight)
            guidance = _sum_present(_guidance(output, attention, batch, train_cfg, step), _self_training(output, attention, batch, train_cfg))
            if guidance is not None:
                loss = loss + guidance
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            grad_norm = nn.utils.clip_grad_norm_(model.parameters(), train_cfg.grad_clip)
            optimizer.step()
            step += 1
            dead_steps = check_density(output.opacity, dead_steps, step, options.out, context)
            losses = _step_losses(loss, colour_loss, depth_loss, guidance, grad_norm, context)  # every rank joins the reduction
            if monitor is not None:
                monitor.after_step(step, losses, schedule)
                if step % train_cfg.val_every == 0:
                    _keep_best(monitor.validate(model, step), options.out, model, preset, step)
            stopping = any_rank(stop.requested, context)
            if context.is_main and (step % train_cfg.checkpoint_every == 0 or stopping or step == train_cfg.max_steps):
                _save_step_checkpoint(options.out, model, preset, step, optimizer, train_cfg.keep_checkpoints)
            if stopping:
                break
    if monitor is not None:
        monitor.close()
    return step


# ---------------------------------------------------------------- one step


class _RenderStep(nn.Module):
    """encode_scene + render_rays as one forward, so that DDP (which hooks `forward`) and
    torch.compile see the whole step."""

    def __init__(self, model: SlotLifter) -> None:
        super().__init__()
        self.model = model

    def forward(self, batch: Batch, schedule: StepSchedule) -> tuple[RenderOutput, Tensor]:
        """-> the rendered rays and slot attention's weights [B, K, V, h, w] (for slot guidance)."""
        encoding = self.model.encode_scene(batch.source, slot_noise=schedule.slot_noise)
        output = self.model.render_rays(encoding, batch.rays, lift_keep_ratio=schedule.lift_keep_ratio, background_box=schedule.background_box)
        return output, encoding.attention


def _encoder_view(batch: Batch, model: SlotLifter, train: TrainConfig) -> Batch:
    """The batch as the model sees it: for a depth-input encoder, each source view's depth is
    hidden with probability `depth_input_dropout` (slot guidance keeps all of it)."""
    source = batch.source
    if not model.config.encoder.depth_input or train.depth_input_dropout == 0:
        return batch
    hidden = torch.rand(source.view_mask.shape, device=source.depth.device) < train.depth_input_dropout
    return replace(batch, source=replace(source, depth=torch.where(hidden[..., None, None], torch.nan, source.depth)))


# a source view sees a ray's surface point if its own depth there is within this (model units)
_VISIBILITY_TOLERANCE = 0.05


def _guidance(output: RenderOutput, attention: Tensor, batch: Batch, train: TrainConfig, step: int) -> Tensor | None:
    """The weighted slot-guidance loss of this step, None while it is off."""
    follow_weights = (train.slot_guidance_render_weight, train.slot_guidance_distill_weight)
    if step >= train.slot_guidance_steps or train.slot_guidance_weight == sum(follow_weights) == 0:
        return None
    loss = torch.zeros((), device=attention.device)
    if train.slot_guidance_weight > 0:
        box = LocalityBox(train.background_box, train.background_floor)
        partition = slot_guidance_loss(
            attention.float(), batch.source, box, train.slot_guidance_position_weight, train.slot_guidance_slot_cost
        )
        loss = loss + train.slot_guidance_weight * partition
    if sum(follow_weights) > 0:
        rays = batch.rays
        surface, valid = surface_attention(
            attention.float(), rays.origins, rays.directions, batch.target_depth, batch.source, _VISIBILITY_TOLERANCE
        )
        for weight, follow in zip(follow_weights, (render_guidance_loss, attention_distill_loss)):
            if weight > 0:
                loss = loss + weight * follow(output.slot_probs, surface, valid)
    return loss


def _self_training(output: RenderOutput, attention: Tensor, batch: Batch, train: TrainConfig) -> Tensor | None:
    """The weighted pseudo-label losses of this step (rendered rays, slot attention's tokens),
    None while both are off or nothing is labelled."""
    weigh = {"background_weight": train.pseudo_label_background_weight, "object_balance": train.pseudo_label_object_balance}
    rendered = attended = None
    if train.pseudo_label_weight > 0:
        rendered = pseudo_label_loss(output.slot_probs, batch.target_pseudo_label, **weigh)
    if train.pseudo_label_attention_weight > 0:
        token_probs = attention.float().flatten(2).transpose(1, 2)  # [B, K, V, h, w] -> [B, V*h*w, K]
        attended = pseudo_label_loss(token_probs, token_pseudo_labels(batch.source_pseudo_label, attention.shape[-2:]), **weigh)
    return _sum_present(
        None if rendered is None else train.pseudo_label_weight * rendered,
        None if attended is None else train.pseudo_label_attention_weight * attended,
    )


def _sum_present(*losses: Tensor | None) -> Tensor | None:
    present = [loss for loss in losses if loss is not None]
    return sum(present[1:], present[0]) if present else None


def training_loss(
    output: RenderOutput, batch: Batch, depth_weight: float, colour_weight: float = 1.0
) -> tuple[Tensor, Tensor, Tensor | None]:
    """(total, colour, depth) losses; colour and depth unweighted, as logged. Colour: MSE,
    coarse and fine passes averaged. Depth: L1 on distance along the ray where the ground truth
    has a surface (robust to the large errors at object silhouettes); None when its weight is 0."""
    passes = [output] if output.coarse is None else [output, output.coarse]
    colour = torch.stack([F.mse_loss(p.rgb.float(), batch.target_rgb) for p in passes]).mean()
    if depth_weight == 0:
        return colour_weight * colour, colour, None
    has_surface = torch.isfinite(batch.target_depth)
    depth = torch.stack([(p.depth.float() - batch.target_depth)[has_surface].abs().mean() for p in passes]).mean()
    return colour_weight * colour + depth_weight * depth, colour, depth


def check_density(opacity: Tensor, dead_steps: int, step: int, run_dir: Path, context: DistributedContext) -> int:
    """opacity [B, R] of this step's rays -> the number of steps in a row, up to this one, that
    rendered nothing on any rank; DeadDensityError when it reaches DEAD_DENSITY_STEPS."""
    dead_steps = 0 if any_rank(bool(opacity.detach().max() > 0), context) else dead_steps + 1
    if dead_steps >= DEAD_DENSITY_STEPS:
        raise DeadDensityError(
            f"{run_dir}: the rendered density has been zero on every training ray for {dead_steps} steps in a row "
            f"(steps {step - dead_steps + 1}-{step}): the density, a ReLU of the decoder's slot logits, is zero at every "
            "point, so no gradient reaches those logits and the run cannot recover. Start it again in a new run folder "
            "with another train.seed, a lower train.lr or model.decoder.density_activation softplus, which is never zero "
            "(its checkpoints so far are kept)."
        )
    return dead_steps


def _step_losses(
    loss: Tensor, colour: Tensor, depth: Tensor | None, guidance: Tensor | None, grad_norm: Tensor, context: DistributedContext
) -> StepLosses:
    colour_mse = mean_over_ranks(colour.item(), context)
    return StepLosses(
        total=mean_over_ranks(loss.item(), context),
        colour=colour_mse,
        depth=None if depth is None else mean_over_ranks(depth.item(), context),
        guidance=None if guidance is None else mean_over_ranks(guidance.item(), context),
        psnr=-10.0 * torch.log10(torch.tensor(max(colour_mse, 1e-10))).item(),
        grad_norm=float(grad_norm),
    )


def _autocast(device: torch.device):
    """bf16 autocast on CUDA; full precision on CPU, where no training run has yet checked what
    bf16 does to quality (inference checked: perception's `precision`)."""
    return autocast(device, torch.bfloat16 if device.type == "cuda" else torch.float32)


# ---------------------------------------------------------------- setup


def _resolve_preset(options: TrainOptions) -> Preset:
    preset = load_preset(options.preset)
    files = (options.config,) if isinstance(options.config, (str, Path)) else options.config or ()
    for file in files:
        overrides = yaml.safe_load(Path(file).read_text()) or {}
        if not isinstance(overrides, dict):
            raise ValueError(f"{file}: expected a mapping of preset overrides, e.g. {{train: {{lr: 1.0e-4}}}}")
        try:
            preset = with_overrides(preset, overrides)
        except PresetError as error:
            raise PresetError(f"{file}: {error}") from None
    if options.steps is not None:
        preset = replace(preset, train=replace(preset.train, max_steps=options.steps))
    return preset


def _model_and_optimizer(options: TrainOptions, preset: Preset, context: DistributedContext):
    """A fresh model, or the one of the run's latest checkpoint with its optimiser, step and
    RNG states when resuming. A run folder is never silently overwritten."""
    latest = latest_checkpoint(options.out)
    if options.init_from is not None and latest is not None:
        raise ValueError(f"--init-from starts a new run, but {options.out} already holds checkpoints; resume it without --init-from")
    if latest is not None and not options.resume:
        raise FileExistsError(f"{options.out} already holds checkpoints (latest {latest.name}); pass --resume to continue it or choose another --out")
    if options.resume and latest is None:
        raise FileNotFoundError(f"--resume: no checkpoint in {options.out / 'checkpoints'}")
    torch.manual_seed(preset.train.seed)
    if latest is None:
        model, state = SlotLifter(preset.model), None
        if options.init_from is not None:
            fresh = ckpt.load_weights_into(model, options.init_from)
            if context.is_main:
                print(f"weights from {options.init_from}; {len(fresh)} tensors had none and start fresh: {', '.join(fresh) or '-'}")
    else:
        model, _, state = ckpt.load_checkpoint(latest, map_location="cpu", expected=preset)
    model.to(context.device).train()
    optimizer = build_optimizer(trainable_parameters(model, preset.train.trainable), preset.train.lr, preset.train.weight_decay, preset.train.optimizer)
    if state is not None:
        optimizer.load_state_dict(state.optimizer)
        ckpt.restore_rng_state(state.rng)
    if context.is_main:
        options.out.mkdir(parents=True, exist_ok=True)
        (options.out / "config.yaml").write_text(yaml.safe_dump(preset_to_dict(preset), sort_keys=False))
    return model, optimizer, 0 if state is None else state.step


def trainable_parameters(model: nn.Module, prefixes: tuple[str, ...]) -> list[nn.Parameter]:
    """The parameters whose names start with one of `prefixes` (all when empty); the others are
    frozen (requires_grad False). A prefix that names no parameter is an error, not a no-op."""
    named = dict(model.named_parameters())
    for prefix in prefixes:
        if not any(name.startswith(prefix) for name in named):
            raise ValueError(f"TrainConfig.trainable: {prefix!r} names no parameter of the model (e.g. {next(iter(named))!r})")
    for name, parameter in named.items():
        parameter.requires_grad_(not prefixes or name.startswith(prefixes))
    return [parameter for parameter in named.values() if parameter.requires_grad]


def split_dataset(
    data_dir: Path, split: str, preset: Preset, pseudo_labels: Path | None = None, *, labelled_only: bool = False
) -> SceneRayDataset:
    """One split of a data set, read the way training reads it (the preset's sizes, rays and
    views), its rays carrying the labels of a pseudo-label folder if one is given (and, with
    `labelled_only`, only the scenes it labels)."""
    single_view = preset.model.lifting.view_aggregation == "single"
    train = preset.train
    scenes = open_scenes(data_dir, split, num_source_views=preset.data.num_source_views)
    if labelled_only:
        scenes = _labelled_scenes(scenes, pseudo_labels)
    return SceneRayDataset(
        scenes,
        preset.data,
        ray_batch=train.ray_batch,
        target_roles=RAY_ROLES[train.ray_views],
        max_source_views=1 if single_view else None,
        seed=train.seed,
        object_rays=(train.object_ray_fraction, LocalityBox(train.background_box, train.background_floor)),
        pseudo_labels=pseudo_labels,
        # only training draws rays from labels; val and test are read as full scenes
        boundary_ray_fraction=train.boundary_ray_fraction if split == "train" else 0.0,
        per_object_ray_fraction=train.per_object_ray_fraction if split == "train" else 0.0,
    )


def _labelled_scenes(scenes: SceneSource, pseudo_labels: Path | None) -> SceneSubset:
    if pseudo_labels is None:
        raise ValueError("train.pseudo_labelled_only needs a pseudo-label folder (--pseudo-labels)")
    labelled = [index for index in range(len(scenes)) if label_path(pseudo_labels, scenes.meta(index).scene_id).is_file()]
    if not labelled:
        raise ValueError(f"--pseudo-labels {pseudo_labels}: labels none of the split's {len(scenes)} scenes")
    return SceneSubset(scenes, labelled)


def _train_loader(options: TrainOptions, preset: Preset, context: DistributedContext, start_step: int):
    train_cfg = preset.train
    weights = {"pseudo_label_weight": train_cfg.pseudo_label_weight, "pseudo_label_attention_weight": train_cfg.pseudo_label_attention_weight}
    if (max(weights.values()) > 0) != (options.pseudo_labels is not None):
        raise ValueError(
            f"train.{' and '.join(f'{name} {value}' for name, value in weights.items())} and --pseudo-labels {options.pseudo_labels}: "
            "self-training needs both a positive weight and a pseudo-label folder"
        )
    if options.pseudo_labels is not None and not (options.pseudo_labels / INFO_FILE).is_file():
        raise FileNotFoundError(f"--pseudo-labels {options.pseudo_labels}: no {INFO_FILE} (make it with `slotlifter pseudo-labels`)")
    dataset = split_dataset(options.data, "train", preset, options.pseudo_labels, labelled_only=train_cfg.pseudo_labelled_only)
    if train_cfg.scene_batch % context.world_size:
        raise ValueError(f"train.scene_batch {train_cfg.scene_batch} is not divisible by the {context.world_size} processes")
    sampler = StepBatchSampler(
        len(dataset),
        train_cfg.scene_batch // context.world_size,
        rank=context.rank,
        world_size=context.world_size,
        seed=train_cfg.seed,
        start_step=start_step,
        max_steps=train_cfg.max_steps,
    )
    return torch.utils.data.DataLoader(
        dataset,
        batch_sampler=sampler,
        collate_fn=make_collate(preset.data.near, preset.data.far),
        num_workers=options.workers,
        pin_memory=context.device.type == "cuda",
        persistent_workers=options.workers > 0,
        # its own generator: the DataLoader draws a worker base seed from the global torch RNG
        # when iterated, which would shift the model's random numbers on every resume
        generator=torch.Generator().manual_seed(train_cfg.seed),
    )


def _wrap(model: SlotLifter, context: DistributedContext, compile_model: bool) -> nn.Module:
    step_module: nn.Module = _RenderStep(model)
    if context.is_distributed:
        step_module = DistributedDataParallel(step_module, device_ids=[context.device.index] if context.device.type == "cuda" else None)
    return torch.compile(step_module) if compile_model else step_module


def _monitor(options: TrainOptions, preset: Preset, context: DistributedContext, step: int) -> RunMonitor | None:
    if not context.is_main:
        return None
    try:
        val_data = split_dataset(options.data, "val", preset)
    except ValueError as error:  # a data set without a val split trains without validation
        print(f"no validation: {error}")
        val_data = None
    return RunMonitor(options.out, step, preset.train.max_steps, val_data, preset.train.val_scenes, preset.train.log_every)


# ---------------------------------------------------------------- checkpoints

_STEP_FILE = re.compile(r"step_(\d+)\.pt$")


def checkpoint_dir(run_dir: Path) -> Path:
    return Path(run_dir) / "checkpoints"


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The run's step checkpoint with the highest step, None if it has none."""
    found = [(int(m.group(1)), p) for p in checkpoint_dir(run_dir).glob("step_*.pt") if (m := _STEP_FILE.search(p.name))]
    return max(found)[1] if found else None


def _save_step_checkpoint(run_dir: Path, model, preset: Preset, step: int, optimizer, keep: int) -> None:
    directory = checkpoint_dir(run_dir)
    ckpt.save_checkpoint(directory / f"step_{step:07d}.pt", model, preset, step=step, optimizer=optimizer, rng=ckpt.capture_rng_state())
    steps = sorted((int(m.group(1)), p) for p in directory.glob("step_*.pt") if (m := _STEP_FILE.search(p.name)))
    for _, old in steps[:-keep]:
        old.unlink()


def _keep_best(summary, run_dir: Path, model, preset: Preset, step: int) -> None:
    """Model selection on the val split: keep the checkpoint with the best val FG-ARI."""
    if summary is None or summary.fg_ari is None:
        return
    best_path = checkpoint_dir(run_dir) / "best.pt"
    record = checkpoint_dir(run_dir) / "best.yaml"
    previous = yaml.safe_load(record.read_text())["fg_ari"] if record.is_file() else -1.0
    if summary.fg_ari > previous:
        ckpt.save_checkpoint(best_path, model, preset, step=step)
        record.write_text(yaml.safe_dump({"step": step, "fg_ari": float(summary.fg_ari)}))
