"""The optimiser: Lion (Chen et al. 2023) from the `lion-pytorch` package, as the paper uses, or
AdamW, which learned slot attention's partition several times faster in our CPU-budget runs
(models/slotlifter-tabletop.md)."""

from __future__ import annotations

import torch
from lion_pytorch import Lion


def build_optimizer(parameters, lr: float, weight_decay: float, kind: str = "lion") -> torch.optim.Optimizer:
    """Lion with the paper's betas (0.9, 0.99), or AdamW. The learning rate set here is only the
    initial value: the trainer writes each step's scheduled rate into the parameter groups."""
    if kind == "lion":
        return Lion(parameters, lr=lr, betas=(0.9, 0.99), weight_decay=weight_decay)
    if kind == "adamw":
        return torch.optim.AdamW(parameters, lr=lr, weight_decay=weight_decay)
    raise ValueError(f"unknown optimizer {kind!r}; known: lion, adamw")


def set_learning_rate(optimizer: torch.optim.Optimizer, lr: float) -> None:
    for group in optimizer.param_groups:
        group["lr"] = lr
