"""Session 55: novel-view PSNR per scene of two tools/psnr_ceiling.py outputs (lines "SCENE: ... model_psnr X, ..."),
paired scene by scene with the project's `metrics.paired_difference`: python THIS A.txt B.txt (B - A)."""
import re
import sys

from slotlifter_node.training import metrics


def model_psnr(path: str) -> dict[str, float]:
    found = {}
    for line in open(path):
        match = re.match(r"^(\d{6}):.*model_psnr ([\d.]+)", line)
        if match:
            found[match.group(1)] = float(match.group(2))
    return found


a, b = model_psnr(sys.argv[1]), model_psnr(sys.argv[2])
print(f"Made by: `python models/slotlifter-tabletop.run/session55/paired_psnr.py {sys.argv[1]} {sys.argv[2]}`\n")
for scene in (s for s in b if s in a):
    print(f"{scene}: {a[scene]:.3f} -> {b[scene]:.3f} ({b[scene] - a[scene]:+.3f})")
scenes, mean_a, mean_b, diff, error, higher = metrics.paired_difference(a, b)
print(f"{scenes} scenes: {mean_a:.3f} -> {mean_b:.3f}, paired {diff:+.3f} (standard error {error:.3f}), {higher} higher, "
      f"{sum(b[s] < a[s] for s in a if s in b)} lower")
