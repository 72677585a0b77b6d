"""Session 55: novel-view PSNR per scene of two outputs, paired scene by scene with the project's
`metrics.paired_difference`: python THIS A B (B - A), each a tools/psnr_ceiling.py output (lines "SCENE: ... model_psnr
X, ...") or, since session 56, PATH:VARIANT, a variant of a trial's output (lines "SCENE VARIANT:X ...", as
session56/surfel_trial.py prints them)."""
import re
import shlex
import sys

from slotlifter_node.training import metrics


def model_psnr(spec: str) -> dict[str, float]:
    path, _, variant = spec.partition(":")
    pattern = rf"^(\d{{6}})(?: |.* ){re.escape(variant)}:([\d.]+)" if variant else r"^(\d{6}):.*model_psnr ([\d.]+)"
    return {m.group(1): float(m.group(2)) for m in (re.match(pattern, line) for line in open(path)) if m}


a, b = model_psnr(sys.argv[1]), model_psnr(sys.argv[2])
print(f"Made by: `python models/slotlifter-tabletop.run/session55/paired_psnr.py {shlex.join(sys.argv[1:3])}`\n")
for scene in (s for s in b if s in a):
    print(f"{scene}: {a[scene]:.3f} -> {b[scene]:.3f} ({b[scene] - a[scene]:+.3f})")
scenes, mean_a, mean_b, diff, error, higher = metrics.paired_difference(a, b)
print(f"{scenes} scenes: {mean_a:.3f} -> {mean_b:.3f}, paired {diff:+.3f} (standard error {error:.3f}), {higher} higher, "
      f"{sum(b[s] < a[s] for s in a if s in b)} lower")
