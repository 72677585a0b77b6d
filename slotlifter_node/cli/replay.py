"""`slotlifter replay BAG ...`: run the perception pipeline over a recorded bag, write a result bag."""

from __future__ import annotations

import sys
from pathlib import Path


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "replay", help="offline replay of a recorded bag (ROS 2 mcap/sqlite3 or ROS 1) into a result bag",
        description="Replay a recorded bag through the perception pipeline. Start with --inspect BAG to see its "
                    "topics and a proposed --topics config.",
    )
    parser.add_argument("bag", type=Path, help="ROS 2 bag folder, .mcap or .db3 file, or ROS 1 .bag file")
    parser.add_argument("--inspect", action="store_true", help="list topics, types, counts and rates, propose a topic config, and exit")
    parser.add_argument("--topics", type=Path, help="topic config YAML (camera name -> image, camera_info topics; extrinsics)")
    parser.add_argument("--rig", type=Path, help="rig file: camera names, workspace, and poses when extrinsics: rig")
    parser.add_argument("--checkpoint", type=Path, help="trained model checkpoint (.pt)")
    parser.add_argument("--out", type=Path, help="result bag folder to write (or to continue with --resume)")
    parser.add_argument("--rate", type=float, default=None, help="replay at RATE x the recorded speed (default: as fast as possible)")
    parser.add_argument("--resume", action="store_true", help="continue an interrupted replay into the same --out")
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="result bag storage (default: %(default)s)")
    parser.add_argument("--params", type=Path, help="node params YAML (sync slop, queue, output topics); default: the node's defaults")
    parser.add_argument("--passthrough", action="store_true", help="also copy each frame set's input messages into the result bag")
    parser.add_argument("--ply-dir", type=Path, help="write one PLY per object per frame set here")
    parser.add_argument("--panel-dir", type=Path, help="write one PNG mask panel per frame set here")
    parser.add_argument("--segment-seconds", type=float, default=None, help="close an output segment at least this often; bounds what a crash loses (default: SegmentPolicy's)")
    parser.add_argument("--render-size", type=int, default=None, help="mask render resolution (square; default: the pipeline's)")
    parser.add_argument("--device", default="cpu", help="torch device (default: %(default)s)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=_run)


def _run(args) -> int:
    from slotlifter_node import replay
    from slotlifter_node.transport.bag import BagError

    try:
        if args.inspect:
            print(replay.inspect_bag(args.bag).format())
            return 0
        options = _options(args)
        perception = _perception(args, options.rig)
        summary = replay.replay(options, perception)
    except (replay.ReplayError, BagError, _UsageError) as error:
        print(f"slotlifter replay: {error}", file=sys.stderr)
        return 2
    print(summary.format())
    print(f"results: {options.out}")
    return summary.exit_code


class _UsageError(ValueError):
    pass


def _options(args):
    from dataclasses import replace

    from slotlifter_node.geometry.rig import RigFileError, load_rig
    from slotlifter_node.node.params import NodeParams, ParamsError
    from slotlifter_node.replay import ReplayOptions, load_topic_config
    from slotlifter_node.transport.bag import SegmentPolicy

    missing = [flag for flag, value in (("--topics", args.topics), ("--rig", args.rig), ("--checkpoint", args.checkpoint), ("--out", args.out)) if value is None]
    if missing:
        raise _UsageError(f"replay needs {', '.join(missing)} (or --inspect)")
    if args.rate is not None and not args.rate > 0:
        raise _UsageError(f"--rate must be positive, got {args.rate}")
    try:
        rig = load_rig(args.rig)
        params = NodeParams.from_yaml(args.params) if args.params else NodeParams()
    except (RigFileError, ParamsError) as error:
        raise _UsageError(str(error)) from None
    segments = SegmentPolicy() if args.segment_seconds is None else replace(SegmentPolicy(), max_seconds=args.segment_seconds)
    return ReplayOptions(
        bag=args.bag, topics=load_topic_config(args.topics), rig=rig, out=args.out, rate=args.rate,
        resume=args.resume, storage=args.storage, params=params, passthrough=args.passthrough,
        ply_dir=args.ply_dir, panel_dir=args.panel_dir, segments=segments, progress=not args.no_progress,
    )


def _perception(args, rig):
    from dataclasses import replace

    from slotlifter_node.perception.pipeline import Perception, PerceptionConfig
    from slotlifter_node.training.checkpoint import CheckpointError, load_checkpoint

    if not args.checkpoint.exists():
        raise _UsageError(f"--checkpoint {args.checkpoint}: no such file")
    try:
        model, preset, _ = load_checkpoint(args.checkpoint, map_location=args.device)
    except CheckpointError as error:
        raise _UsageError(str(error)) from None
    config = PerceptionConfig()
    if args.render_size is not None:
        config = replace(config, render_size=(args.render_size, args.render_size))
    return Perception(model, preset, config, rig)
