"""One checkpoint from two: the partition of one, the colour of the other (`decoder.separate_appearance`).

    python tools/attach_appearance.py PARTITION.pt APPEARANCE.pt --out DST.pt [--half]

PARTITION.pt gives every weight and the config; APPEARANCE.pt's decoder becomes the appearance
decoder, which renders the colour. Both must share every weight outside their decoders (a
fine-tune of the decoder from the same file), or the command fails naming the first that differs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from slotlifter_node.training.checkpoint import attach_appearance


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("partition", type=Path, help="checkpoint whose masks, depth and config are kept")
    parser.add_argument("appearance", type=Path, help="checkpoint whose decoder renders the colour")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--half", action="store_true", help="store float16 weights (the shipping export)")
    args = parser.parse_args()
    print(f"wrote {attach_appearance(args.partition, args.appearance, args.out, half=args.half)}")


if __name__ == "__main__":
    main()
