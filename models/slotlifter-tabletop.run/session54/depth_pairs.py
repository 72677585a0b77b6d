"""The depth input's effect on val 40-69, one matched pair of runs a seed (session 54).

Each pair: stage 10's partition recipe (`session44/edges10-ft.yaml`, seed 0; `session47/edges10-seed1.yaml`,
`edges10-seed2.yaml`) from stage 9's file, without and with `session53/depth-input.yaml`: the same scene order and rays,
the depth input the only change. Prints each pair's paired difference (own masks) and their mean, and draws them.

    python models/slotlifter-tabletop.run/session54/depth_pairs.py
"""
import sys
from pathlib import Path

import cv2
import numpy as np

from slotlifter_node.training import metrics

sys.path.insert(0, "tools")
from refinement_sweep import combined_scores, scene_means  # noqa: E402

RUN = Path("models/slotlifter-tabletop.run")
PAIRS = {  # seed: (without depth, with depth)
    0: (RUN / "session44/scores-edges10-1500-40-70.json", RUN / "session54/scores-depthin-s9-1500-40-70.json"),
    1: (RUN / "session47/scores-seed1-1500-40-70.json", RUN / "session54/scores-depthin-s9-seed1-1500-40-70.json"),
    2: (RUN / "session48/scores-seed2-1500-40-70.json", RUN / "session54/scores-depthin-s9-seed2-1500-40-70.json"),
}
METRICS = {"FG-ARI": (0, 0), "NV-FG-ARI": (1, 0), "ARI": (0, 1), "NV-ARI": (1, 1), "mIoU": (0, 2), "NV-mIoU": (1, 2)}


def own_mask_means(path: Path, role: int, metric: int) -> dict[int, float]:
    """{scene position: the scene's mean of one role's metric} of the own masks in a `--scores-out` file."""
    return scene_means(combined_scores([path])["own masks"], role, metric)


pairs = {seed: paths for seed, paths in PAIRS.items() if paths[1].exists()}
differences = {name: [metrics.paired_difference(*(own_mask_means(p, *where) for p in pairs[seed])) for seed in pairs]
               for name, where in METRICS.items()}
print("| own masks, val 40-69 | " + " | ".join(f"seed {s}: with - without (SE, scenes higher)" for s in pairs)
      + " | mean of the seeds (SD of the seeds) |")
print("| --- " * (len(pairs) + 2) + "|")
for name, results in differences.items():
    cells = [f"{r[3]:+.3f} ({r[4]:.3f}, {r[5]})" for r in results]
    values = np.array([r[3] for r in results])
    spread = f"{values.std(ddof=1):.3f}" if len(values) > 1 else "n/a"
    print(f"| {name} | " + " | ".join(cells) + f" | {values.mean():+.3f} ({spread}) |")

WIDTH, HEIGHT, LEFT, TOP, BOTTOM, RANGE = 900, 360, 90, 50, 50, 0.05  # y axis: -RANGE..+RANGE
COLOURS = [(200, 80, 30), (40, 140, 40), (30, 30, 200)]  # BGR, one a seed
image = np.full((HEIGHT, WIDTH, 3), 255, np.uint8)


def y_of(value: float) -> int:
    """Pixel row of a difference, clipped to the plot."""
    value = max(-RANGE, min(RANGE, value))
    return int(TOP + (RANGE - value) / (2 * RANGE) * (HEIGHT - TOP - BOTTOM))


def text(words: str, at: tuple[int, int], scale: float = 0.45) -> None:
    cv2.putText(image, words, at, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1, cv2.LINE_AA)


for tick in np.arange(-RANGE, RANGE + 1e-9, 0.01):
    cv2.line(image, (LEFT, y_of(tick)), (WIDTH - 20, y_of(tick)), (200, 200, 200) if abs(tick) > 1e-9 else (0, 0, 0), 1)
    text(f"{tick:+.2f}", (LEFT - 55, y_of(tick) + 5))
column = (WIDTH - LEFT - 20) / len(METRICS)
for m, name in enumerate(METRICS):
    text(name, (int(LEFT + column * (m + 0.3)), HEIGHT - BOTTOM + 25))
    for k, seed in enumerate(pairs):
        result = differences[name][k]
        x = int(LEFT + column * (m + 0.5) + (k - (len(pairs) - 1) / 2) * 18)
        cv2.line(image, (x, y_of(result[3] - result[4])), (x, y_of(result[3] + result[4])), COLOURS[k], 2)
        cv2.circle(image, (x, y_of(result[3])), 5, COLOURS[k], -1)
for k, seed in enumerate(pairs):
    cv2.circle(image, (LEFT + 10 + 90 * k, 20), 5, COLOURS[k], -1)
    text(f"seed {seed}", (LEFT + 20 + 90 * k, 25))
text("with depth - without, paired over val 40-69 (bars: one standard error); own masks", (LEFT + 300, 25), 0.4)
cv2.imwrite(str(RUN / "session54/depth-input-pairs-val40-69.png"), image)
