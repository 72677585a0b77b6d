"""Slots stage 9's argmax uses (>= 10 source pixels in a scene) against the scene's object count, val 40-69 (session 45).

Reads the renders `tools/refinement_sweep.py --cache runs/exp/s44/cache-shipped` kept in session 44 (on that machine only).

    python models/slotlifter-tabletop.run/session45/slots_used.py
"""
from collections import defaultdict

import numpy as np
import torch

by_count = defaultdict(list)
for index in range(40, 70):
    stored = torch.load(f"runs/exp/s44/cache-shipped/{index:03d}.pt", weights_only=False)
    pixels, objects = np.zeros(8), set()
    for view, prediction in stored["rendered"]:
        if view.role == "source":
            pixels += np.bincount(prediction.slot_probs.argmax(0).numpy().ravel(), minlength=8)
            objects |= set(np.unique(view.target.instance.numpy())) - {0}
    by_count[len(objects)].append(int((pixels >= 10).sum()))
print("| objects | scenes | slots used (of 8, slot 0 the background) |\n| --- | --- | --- |")
for count in sorted(by_count):
    print(f"| {count} | {len(by_count[count])} | {', '.join(map(str, by_count[count]))} |")
