"""`slotlifter sim ...`: the simulated rig's commands (generate a data set, preview a scene, record a bag)."""

from __future__ import annotations

import argparse
import sys


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("sim", help="simulated rig: data sets, previews, bags")
    commands = parser.add_subparsers(dest="sim_command", required=True, metavar="SIM_COMMAND")
    _add_generate(commands)
    _add_preview(commands)
    from slotlifter_node.cli import sim_record  # `sim record` lives with the bag replay code

    sim_record.add_parser(commands)


def _add_generate(commands) -> None:
    from slotlifter_sim.config import GenerateConfig

    defaults = GenerateConfig(rig_path="", scenes=1, size=1)
    parser = commands.add_parser("generate", help="render a data set of tabletop scenes in the shared format")
    parser.add_argument("--rig", required=True, help="rig file (calibration/rigs/*.yaml)")
    parser.add_argument("--scenes", type=int, required=True, help="number of scenes, all splits together")
    parser.add_argument("--views-per-scene", type=_view_range, default=defaults.views_per_scene, metavar="N|MIN-MAX", help="source views per scene, fixed or drawn per scene (default: %(default)s)")
    parser.add_argument("--novel-views", type=int, default=defaults.novel_views, help="extra views on the upper hemisphere per scene (default: %(default)s)")
    parser.add_argument("--size", type=int, required=True, help="image width in pixels (the rig's K is rescaled)")
    parser.add_argument("--out", required=True, help="output directory (resumed if it holds the same data set)")
    parser.add_argument("--seed", type=int, default=defaults.seed)
    parser.add_argument("--workers", type=int, default=defaults.workers, help="worker processes (default: %(default)s)")
    parser.add_argument("--min-objects", type=int, default=defaults.scene.min_objects)
    parser.add_argument("--max-objects", type=int, default=defaults.scene.max_objects)
    parser.add_argument("--rig-jitter", action=argparse.BooleanOptionalAction, default=defaults.rig_jitter, help="randomise the rig per scene (default: on)")
    parser.add_argument("--val-scenes", type=int, default=None, help="validation scenes (default: 1/12)")
    parser.add_argument("--test-scenes", type=int, default=None, help="test scenes (default: 1/12)")
    parser.add_argument("--supersample", type=int, default=defaults.render.supersample, help="s x s colour rays per pixel")
    parser.set_defaults(func=_generate)


def _add_preview(commands) -> None:
    parser = commands.add_parser("preview", help="a PNG montage (rgb | depth | instances per camera) of one scene")
    parser.add_argument("--rig", help="render a fresh scene through this rig file (with --seed)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--data", help="instead: show a scene of a generated data set")
    parser.add_argument("--scene", default=None, help="scene id within --data (default: the first training scene)")
    parser.add_argument("--out", required=True, help="PNG file to write")
    parser.set_defaults(func=_preview)


def _view_range(text: str) -> tuple[int, int]:
    low, _, high = text.partition("-")
    try:
        views = (int(low), int(high or low))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected N or MIN-MAX, got {text!r}") from None
    if not 1 <= views[0] <= views[1]:
        raise argparse.ArgumentTypeError(f"need 1 <= MIN <= MAX, got {text!r}")
    return views


def _generate(args) -> int:
    from dataclasses import replace

    from slotlifter_sim.config import GenerateConfig
    from slotlifter_sim.generate import generate_dataset

    defaults = GenerateConfig(rig_path=args.rig, scenes=args.scenes, size=args.size)
    config = GenerateConfig(
        rig_path=args.rig,
        scenes=args.scenes,
        size=args.size,
        seed=args.seed,
        views_per_scene=args.views_per_scene,
        novel_views=args.novel_views,
        rig_jitter=args.rig_jitter,
        val_scenes=args.val_scenes,
        test_scenes=args.test_scenes,
        scene=replace(defaults.scene, min_objects=args.min_objects, max_objects=args.max_objects),
        render=replace(defaults.render, supersample=args.supersample),
        workers=args.workers,
    )
    index = generate_dataset(config, args.out)
    counts = ", ".join(f"{len(ids)} {name}" for name, ids in index.splits.items())
    print(f"wrote {args.out}: {counts} scenes at {index.image_size[0]}x{index.image_size[1]}")
    return 0


def _preview(args) -> int:
    from slotlifter_sim.preview import preview_dataset_scene, preview_fresh_scene

    if (args.rig is None) == (args.data is None):
        print("sim preview: give exactly one of --rig (a fresh scene) or --data (a stored one)", file=sys.stderr)
        return 2
    if args.data:
        preview_dataset_scene(args.data, args.scene, args.out)
    else:
        preview_fresh_scene(args.rig, args.seed, args.size, args.out)
    print(f"wrote {args.out}")
    return 0
