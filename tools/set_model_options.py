"""Copy a checkpoint with model options changed that add no parameters (e.g. decoder.backdrop_grid).

    python tools/set_model_options.py SRC.pt --config OPTIONS.yaml --out DST.pt [--half]

OPTIONS.yaml holds nested overrides as `slotlifter train --config` reads them, e.g.
`model: {decoder: {backdrop_grid: 8}}`. The weights must fit the new model unchanged; options
that add parameters need training (`slotlifter train --init-from`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

from slotlifter_node.training.checkpoint import reconfigure


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--config", type=Path, required=True, help="YAML of nested overrides")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--half", action="store_true", help="store float16 weights (the shipping export)")
    args = parser.parse_args()
    overrides = yaml.safe_load(args.config.read_text()) or {}
    print(f"wrote {reconfigure(args.checkpoint, args.out, overrides, half=args.half)}")


if __name__ == "__main__":
    main()
