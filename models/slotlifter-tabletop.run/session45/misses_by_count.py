"""Test FG-ARI / NV-FG-ARI of stage 9's report by the scene's object count (session 45).

    python models/slotlifter-tabletop.run/session45/misses_by_count.py
"""
import json

import numpy as np
import yaml

report = json.load(open("models/slotlifter-tabletop.run/session43/eval-test100.json"))
rows = []
for scene in report["scenes"]:
    objects = yaml.safe_load(open(f"data/tabletop-64/scenes/{scene['scene_id']}/scene.yaml"))["objects"]
    rows.append((len(objects), np.mean(scene["fg_ari"]), np.mean(scene["nv_fg_ari"])))
rows = np.array(rows)
print("| objects | scenes | FG-ARI | NV-FG-ARI |\n| --- | --- | --- | --- |")
for count in sorted(set(rows[:, 0])):
    part = rows[rows[:, 0] == count]
    print(f"| {int(count)} | {len(part)} | {part[:, 1].mean():.3f} | {part[:, 2].mean():.3f} |")
