"""Session 43 trial: novel-view PSNR (all, and by region: tools/psnr_ceiling.py's scene_row) of a file with decoder
options changed, scene by scene; one JSON line per scene and variant, a mean per variant at the end.
python THIS CKPT SPLIT START STOP "VARIANT;..." (scene indices of the split; the variants named below)."""
import dataclasses
import json
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer, scene_row
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir

# "measured backdrop" ({"measured_backdrop": True}, measured-backdrop-val60-67.txt) needs the code of commit 396d7ea: the
# option was removed after that trial (the backdrop's colour from the source pixels that measured nothing)
VARIANTS = {"as shipped": {}, "unseen surface fill": {"unseen_surface_fill": True}}
data = Path("data/tabletop-64")
checkpoint, split, start, stop = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
renderer = ModelRenderer(checkpoint, data, split)
shipped = renderer.model.config
ids = read_dataset_index(data).splits[split]
variants = {name: VARIANTS[name] for name in sys.argv[5].split(";")}
columns = ("model_psnr", "model_psnr_on_object", "model_psnr_on_seen_table", "model_psnr_on_unseen_table", "model_psnr_on_backdrop")
scores = {name: {c: [] for c in columns} for name in variants}
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    for name, settings in variants.items():
        renderer.model.config = dataclasses.replace(shipped, decoder=dataclasses.replace(shipped.decoder, **settings))
        with torch.no_grad():
            row = scene_row(data, ids[index], meta, renderer.novel_views(index, meta), 0.02)
        for c in columns:
            scores[name][c].append(row[c])
        print(json.dumps({"scene": ids[index], "variant": name} | {c: round(row[c], 4) for c in columns}), flush=True)
print(f"mean over {split} scenes {start}-{stop - 1} (per image, then per scene; regions NaN-skipping):")
for name in variants:
    print(f"{name}: " + ", ".join(f"{c.removeprefix('model_psnr_on_') if c != 'model_psnr' else 'all'} {np.nanmean(scores[name][c]):.3f}" for c in columns))
