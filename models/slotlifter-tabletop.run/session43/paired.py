"""Session 43: paired novel-view PSNR per scene, a trial's JSON lines (decoder_trial.py) against a baseline's per-scene
figures. python THIS TRIAL.txt VARIANT BASELINE.txt FORMAT: FORMAT "session42" reads the lines "SCENE NAME:PSNR ..."
of session42/*-val*.txt (the first figure, the shipped search), "ceiling" the lines "SCENE: ... model_psnr X, ..." of
tools/psnr_ceiling.py."""
import json
import re
import sys
import numpy as np

trial = {row["scene"]: row["model_psnr"] for row in map(json.loads, (l for l in open(sys.argv[1]) if l.startswith("{"))) if row["variant"] == sys.argv[2]}
base = {}
for line in open(sys.argv[3]):
    if sys.argv[4] == "session42" and re.match(r"^\d{6} ", line):
        base[line.split()[0]] = float(line.split(":")[1].split()[0])
    elif sys.argv[4] == "ceiling" and re.match(r"^\d{6}:", line):
        base[line.split(":")[0]] = float(re.search(r"model_psnr ([\d.]+)", line).group(1))
scenes = [s for s in trial if s in base]
diff = np.array([trial[s] - base[s] for s in scenes])
for s in scenes:
    print(f"{s}: {base[s]:.3f} -> {trial[s]:.3f} ({trial[s] - base[s]:+.3f})")
print(f"{len(scenes)} scenes: {np.mean([base[s] for s in scenes]):.3f} -> {np.mean([trial[s] for s in scenes]):.3f}, "
      f"paired {diff.mean():+.3f} (standard error {diff.std(ddof=1) / np.sqrt(len(diff)):.3f}), {int((diff > 0).sum())} higher, {int((diff < 0).sum())} lower")
