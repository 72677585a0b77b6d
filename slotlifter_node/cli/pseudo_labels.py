"""`slotlifter pseudo-labels`: training views labelled for self-training, by a checkpoint's refined
segmentation or, with --rgbd, by region growing on the scenes' own depth and colour."""

from __future__ import annotations

from pathlib import Path


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "pseudo-labels", help="label training scenes' views for self-training (train --pseudo-labels)"
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--checkpoint", type=Path, help="label with this checkpoint's refined segmentation")
    source.add_argument(
        "--rgbd", metavar="PRESET", help="label by region growing on each scene's depth and colour, at PRESET's target size (no model)"
    )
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
    from slotlifter_node.training.pseudo_labels import make_pseudo_labels, make_rgbd_pseudo_labels

    scenes = {"split": args.split, "start": args.start, "stop": args.stop, "roles": tuple(args.roles)}
    if args.rgbd:
        done = make_rgbd_pseudo_labels(args.rgbd, args.data, args.out, **scenes)
    else:
        done = make_pseudo_labels(args.checkpoint, args.data, args.out, **scenes)
    print(f"labelled {done} scenes into {args.out}")
    return 0
