"""Pair a refinement_sweep scores file of val scenes 40-49 with the first 10 scenes of a 40-69 one (own masks).

python models/slotlifter-tabletop.run/session57/pair_first_scenes.py SHORT.json LONG.json
"""

import json
import sys

import numpy as np

NAMES = ("FG-ARI", "ARI", "mIoU", "NV-FG-ARI", "NV-ARI", "NV-mIoU")


def per_scene(scenes):
    """[scene][source, novel][FG-ARI, ARI, mIoU][image] -> [scenes, 6] per-scene means."""
    return np.array([[np.mean(scene[role][metric]) for role in (0, 1) for metric in range(3)] for scene in scenes])


short = per_scene(json.load(open(sys.argv[1]))["own masks"])
long = per_scene(json.load(open(sys.argv[2]))["own masks"][: len(short)])
difference = short - long
print(f"own masks, {len(short)} scenes: {sys.argv[1]} (B) against the same scenes of {sys.argv[2]} (A)\n")
print("| | " + " | ".join(NAMES) + " |\n|" + " --- |" * (len(NAMES) + 1))
print("| A | " + " | ".join(f"{v:.3f}" for v in long.mean(0)) + " |")
print("| B | " + " | ".join(f"{v:.3f}" for v in short.mean(0)) + " |")
errors = difference.std(0, ddof=1) / np.sqrt(len(short))
print("| B - A (standard error, scenes higher) | " + " | ".join(f"{m:+.3f} ({e:.3f}, {n})" for m, e, n in zip(difference.mean(0), errors, (difference > 0).sum(0))) + " |")
