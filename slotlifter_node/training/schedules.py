"""Annealed training values as pure functions of the step (spec section 4).

Nothing here holds state: the trainer asks for the values of step `t` and passes them into the
model's `forward` explicitly, so a resumed run gets exactly the values it would have had.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from slotlifter_node.config import TrainConfig
from slotlifter_node.types import LocalityBox


def cosine_anneal(step: int, start: float, end: float, duration: int) -> float:
    """`start` at step 0, `end` from step `duration` on, a half cosine in between."""
    if duration <= 0:
        return end
    progress = min(max(step, 0) / duration, 1.0)
    return end + (start - end) * 0.5 * (1.0 + math.cos(math.pi * progress))


def learning_rate(step: int, base_lr: float, warmup_steps: int, half_life: int, floor_fraction: float) -> float:
    """Linear warm-up from 0, times exponential decay (halving every `half_life` steps) that
    never drops below `floor_fraction` of `base_lr`. The decay counts from step 0, as in the
    reference, so the warm-up and the decay overlap."""
    warmup = min(1.0, step / warmup_steps) if warmup_steps > 0 else 1.0
    decay = max(0.5 ** (step / half_life), floor_fraction) if half_life > 0 else 1.0
    return base_lr * warmup * decay


def slot_noise(step: int, anneal_steps: int) -> float:
    """Slot-initialisation noise sigma: cosine from 1 to 0 over `anneal_steps`."""
    return cosine_anneal(step, 1.0, 0.0, anneal_steps)


def lift_keep_ratio(step: int, anneal_steps: int, start: float = 0.01) -> float:
    """Fraction of rays that get lifted features ("random projection" warm-up):
    1 - cosine_anneal(1 - start -> 0), so `start` (the paper: 1 %) at step 0 rising to 100 %."""
    return 1.0 - cosine_anneal(step, 1.0 - start, 0.0, anneal_steps)


def background_box(step: int, locality_steps: int, half_extent: float, floor: float | None = None) -> LocalityBox | None:
    """The locality constraint's box while it is on, None once it is off."""
    return LocalityBox(half_extent, floor) if step < locality_steps else None


@dataclass(frozen=True)
class StepSchedule:
    """Every annealed value of one training step."""

    lr: float
    slot_noise: float
    lift_keep_ratio: float
    background_box: LocalityBox | None


def schedule_at(step: int, train: TrainConfig) -> StepSchedule:
    """All annealed values at `step` for a `TrainConfig`."""
    return StepSchedule(
        lr=learning_rate(step, train.lr, train.warmup_steps, train.lr_half_life, train.min_lr_factor),
        slot_noise=slot_noise(step, train.slot_noise_steps),
        lift_keep_ratio=lift_keep_ratio(step, train.lift_anneal_steps, train.lift_keep_start),
        background_box=background_box(step, train.locality_steps, train.background_box, train.background_floor),
    )
