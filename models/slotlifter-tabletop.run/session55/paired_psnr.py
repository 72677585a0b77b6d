"""Session 55: novel-view PSNR per scene of two tools/psnr_ceiling.py outputs (lines "SCENE: ... model_psnr X, ..."),
paired scene by scene: python THIS A.txt B.txt (B - A)."""
import re
import sys

import numpy as np


def model_psnr(path: str) -> dict[str, float]:
    found = {}
    for line in open(path):
        match = re.match(r"^(\d{6}):.*model_psnr ([\d.]+)", line)
        if match:
            found[match.group(1)] = float(match.group(2))
    return found


a, b = model_psnr(sys.argv[1]), model_psnr(sys.argv[2])
scenes = [scene for scene in b if scene in a]
diff = np.array([b[s] - a[s] for s in scenes])
print(f"Made by: `python models/slotlifter-tabletop.run/session55/paired_psnr.py {sys.argv[1]} {sys.argv[2]}`\n")
for s in scenes:
    print(f"{s}: {a[s]:.3f} -> {b[s]:.3f} ({b[s] - a[s]:+.3f})")
print(f"{len(scenes)} scenes: {np.mean([a[s] for s in scenes]):.3f} -> {np.mean([b[s] for s in scenes]):.3f}, "
      f"paired {diff.mean():+.3f} (standard error {diff.std(ddof=1) / np.sqrt(len(diff)):.3f}), {int((diff > 0).sum())} higher, {int((diff < 0).sum())} lower")
