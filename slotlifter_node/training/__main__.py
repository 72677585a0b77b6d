"""`python -m slotlifter_node.training ...` = `slotlifter train ...`; the entry torchrun needs:

    torchrun --nproc_per_node 2 -m slotlifter_node.training --preset P --data D --out R
"""

import argparse
import sys

from slotlifter_node.cli.train import add_arguments, run

parser = argparse.ArgumentParser(prog="python -m slotlifter_node.training", description=__doc__.splitlines()[0])
add_arguments(parser)
sys.exit(run(parser.parse_args()))
