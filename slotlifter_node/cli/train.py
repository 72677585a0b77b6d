"""`slotlifter train`: train (or resume) a model on a generated or uORF-format data set."""

from __future__ import annotations

import os
from pathlib import Path


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("train", help="train or resume a model (also under torchrun for DDP)")
    add_arguments(parser)
    parser.set_defaults(func=run)


def add_arguments(parser) -> None:
    """The flags, shared with `python -m slotlifter_node.training` (the torchrun entry)."""
    parser.add_argument("--preset", required=True, help="preset name, e.g. tabletop-small or clevr567")
    parser.add_argument("--data", required=True, type=Path, help="data set folder (ours: with dataset.yaml; or uORF-format)")
    parser.add_argument("--out", required=True, type=Path, help="run folder: config, checkpoints, TensorBoard logs, metrics.jsonl")
    parser.add_argument("--resume", action="store_true", help="continue from the run folder's latest checkpoint")
    parser.add_argument("--steps", type=int, default=None, help="total optimiser steps (default: the preset's train.max_steps)")
    parser.add_argument(
        "--config", type=Path, action="append", default=None,
        help="YAML of nested preset overrides, e.g. 'train: {lr: 1.0e-4}'; give it again to apply another file over it",
    )
    parser.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    parser.add_argument("--compile", action="store_true", help="torch.compile the training step")
    parser.add_argument("--workers", type=int, default=0, help="data-loading worker processes (default: %(default)s)")
    parser.add_argument("--init-from", type=Path, help="start a new run from this checkpoint's weights (fresh optimiser and schedule)")
    parser.add_argument("--pseudo-labels", type=Path, help="pseudo-label folder (`slotlifter pseudo-labels`) for train.pseudo_label_weight")


def run(args) -> int:
    from slotlifter_node.training.trainer import TrainOptions, train

    options = TrainOptions(
        preset=args.preset,
        data=args.data,
        out=args.out,
        resume=args.resume,
        steps=args.steps,
        config=tuple(args.config or ()),
        device=args.device,
        compile=args.compile,
        workers=args.workers,
        init_from=args.init_from,
        pseudo_labels=args.pseudo_labels,
    )
    step = train(options)
    if os.environ.get("RANK", "0") == "0":  # under torchrun, say it once
        print(f"stopped at step {step}; checkpoints in {args.out / 'checkpoints'}")
    return 0
