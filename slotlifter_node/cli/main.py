"""`slotlifter`: one command, one subcommand per job.

Each subcommand lives in its own module of this package and exposes
`add_parser(subparsers)`, which registers its arguments and sets `func(args) -> int`.
A subcommand module imports its heavy dependencies (torch, open3d, ROS) inside `func`, so that
`slotlifter --help` stays fast and a missing optional dependency breaks only its own command.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# subcommand module names, in the order `--help` lists them
SUBCOMMANDS = (
    "model_info",
    "calibrate",
    "train",
    "pseudo_labels",
    "evaluate",
    "sim",
    "replay",
    "launch",
    "demo",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="slotlifter", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        importlib.import_module(f"slotlifter_node.cli.{name}").add_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
