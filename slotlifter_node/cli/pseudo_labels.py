"""`slotlifter pseudo-labels`: a checkpoint's refined segmentation of training views, for self-training."""

from __future__ import annotations

from pathlib import Path


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "pseudo-labels", help="label training scenes' views with a checkpoint's refined segmentation (train --pseudo-labels)"
    )
    parser.add_argument("--checkpoint", required=True, type=Path)
    parser.add_argument("--data", required=True, type=Path, help="data set folder")
    parser.add_argument("--out", required=True, type=Path, help="folder of per-scene label files (cameras already labelled there are skipped)")
    parser.add_argument(
        "--roles", nargs="+", default=["source"], choices=("source", "novel"), help="camera roles to label (default: %(default)s)"
    )
    parser.add_argument("--split", default="train", choices=("train", "val", "test"), help="(default: %(default)s)")
    parser.add_argument("--start", type=int, default=0, help="first scene index of the split (default: %(default)s)")
    parser.add_argument("--stop", type=int, default=None, help="scene index to stop before (default: the split's end)")
    parser.set_defaults(func=run)


def run(args) -> int:
    from slotlifter_node.training.pseudo_labels import make_pseudo_labels

    done = make_pseudo_labels(args.checkpoint, args.data, args.out, split=args.split, start=args.start, stop=args.stop, roles=tuple(args.roles))
    print(f"labelled {done} scenes into {args.out}")
    return 0
