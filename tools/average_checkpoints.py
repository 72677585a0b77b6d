"""Average the weights of checkpoints of one model (weight averaging of a run's steps).

    python tools/average_checkpoints.py --out runs/soup.pt RUN/checkpoints/step_0000500.pt RUN/checkpoints/step_0001000.pt ...

The result is an ordinary checkpoint (no optimiser state) for `slotlifter eval` or export.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from slotlifter_node.training.checkpoint import average_weights


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", type=Path, nargs="+")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    print(f"wrote {average_weights(args.checkpoints, args.out)} from {len(args.checkpoints)} checkpoints")


if __name__ == "__main__":
    main()
