"""`slotlifter sim record --out BAG`: a realistic bag from the live simulated rig (part of `slotlifter sim`)."""

from __future__ import annotations

import sys
from pathlib import Path


def add_parser(sim_commands) -> None:
    """Register `record` in the `slotlifter sim` group (defaults: `slotlifter_sim.record.RecordConfig`)."""
    parser = sim_commands.add_parser("record", help="record a bag (images, camera_info, tf_static, ground truth; depth with --depth) from the live simulated rig")
    parser.add_argument("--out", type=Path, required=True, help="bag to write: a folder for mcap/sqlite3, a .bag file for ros1")
    parser.add_argument("--format", choices=("mcap", "sqlite3", "ros1"), default="mcap", help="ROS 2 mcap or sqlite3, or ROS 1 (default: %(default)s)")
    parser.add_argument("--frames", type=int, default=None, help="frame sets to record (default: RecordConfig's)")
    parser.add_argument("--rig", default="calibration/rigs/sim-tabletop-4cam.yaml", help="rig file (default: %(default)s)")
    parser.add_argument("--width", type=int, default=None, help="image width; the rig's K is rescaled (default: the rig's native size)")
    parser.add_argument("--rate", type=float, default=None, help="frame sets per second of recorded time (default: RecordConfig's)")
    parser.add_argument("--compressed", action="store_true", help="jpeg CompressedImage topics instead of raw images")
    parser.add_argument("--seed", type=int, default=None, help="scene and script seed (default: RecordConfig's)")
    parser.add_argument("--depth", action="store_true", help="also record each camera's registered depth (/<camera>/depth/image_rect, 32FC1), as RGB-D cameras deliver it")
    parser.set_defaults(func=_record)


def _record(args) -> int:
    from dataclasses import replace

    from slotlifter_node.geometry.rig import RigFileError, load_rig
    from slotlifter_sim.record import RecordConfig, record

    defaults = RecordConfig(out=args.out)
    live = replace(defaults.live, width=args.width, with_depth=args.depth,
                   **{name: value for name, value in (("rate_hz", args.rate), ("seed", args.seed)) if value is not None})
    try:
        rig = load_rig(args.rig)
        config = replace(defaults, bag_format=args.format, compressed=args.compressed, live=live,
                         frame_sets=args.frames if args.frames is not None else defaults.frame_sets)
        path = record(rig, config)
    except (RigFileError, ValueError, FileExistsError) as error:
        print(f"slotlifter sim record: {error}", file=sys.stderr)
        return 2
    print(f"wrote {path} ({config.bag_format}, {config.frame_sets} frame sets); list it with: slotlifter replay --inspect {path}")
    return 0
