"""Session 44: novel-view PSNR per scene of a tools/psnr_ceiling.py output (lines "SCENE: ... model_psnr X, ...")
paired against session 43's shipped file on the same scenes (the right-hand figures of
session43/unseen-surface-fill-paired.txt). python THIS CANDIDATE.txt"""
import re
import sys

import numpy as np

shipped = {}
for line in open("models/slotlifter-tabletop.run/session43/unseen-surface-fill-paired.txt"):
    match = re.match(r"^(\d{6}): [\d.]+ -> ([\d.]+)", line)
    if match:
        shipped[match.group(1)] = float(match.group(2))
candidate = {}
for line in open(sys.argv[1]):
    match = re.match(r"^(\d{6}):.*model_psnr ([\d.]+)", line)
    if match:
        candidate[match.group(1)] = float(match.group(2))
scenes = [scene for scene in candidate if scene in shipped]
diff = np.array([candidate[s] - shipped[s] for s in scenes])
for s in scenes:
    print(f"{s}: {shipped[s]:.3f} -> {candidate[s]:.3f} ({candidate[s] - shipped[s]:+.3f})")
print(f"{len(scenes)} scenes: {np.mean([shipped[s] for s in scenes]):.3f} -> {np.mean([candidate[s] for s in scenes]):.3f}, "
      f"paired {diff.mean():+.3f} (standard error {diff.std(ddof=1) / np.sqrt(len(diff)):.3f}), {int((diff > 0).sum())} higher, {int((diff < 0).sum())} lower")
