"""Session 43 trial (for the next session): `decoder.unseen_surface_fill` with a sharper fade towards the far bound -
the rule's `beyond_far_weight` onset moved from 0.9 (the shipped file) to ONSET, optionally times the rendered opacity
to a POWER - novel-view PSNR per scene (tools/psnr_ceiling.py's scene_row), JSON lines as decoder_trial.py.
python THIS CKPT START STOP "ONSET,POWER;..." (val scene indices; CKPT with unseen_surface_fill on)."""
import json
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer, scene_row
import slotlifter_node.model.slotlifter as slotlifter
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir
from slotlifter_node.model.render import beyond_far_weight

setting = {}
_with = slotlifter.SlotLifter._with_measured_colour


def faded(distance, far):
    weight = beyond_far_weight(distance, far, onset=setting["onset"])
    return 1.0 - (1.0 - weight) * setting["opacity"] ** setting["power"]  # the rule uses 1 - this


def with_measured(self, decoder, encoding, rays, t, rendered, *args):
    setting["opacity"] = rendered.opacity
    return _with(self, decoder, encoding, rays, t, rendered, *args)


slotlifter.beyond_far_weight, slotlifter.SlotLifter._with_measured_colour = faded, with_measured
data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
ids = read_dataset_index(data).splits["val"]
variants = [tuple(float(x) for x in v.split(",")) for v in sys.argv[4].split(";")]
scores = {v: [] for v in variants}
for index in range(int(sys.argv[2]), int(sys.argv[3])):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    for onset, power in variants:
        setting.update(onset=onset, power=power)
        with torch.no_grad():
            row = scene_row(data, ids[index], meta, renderer.novel_views(index, meta), 0.02)
        scores[onset, power].append(row["model_psnr"])
        print(json.dumps({"scene": ids[index], "variant": f"onset {onset}, opacity power {power}", "model_psnr": round(row["model_psnr"], 4),
                          "model_psnr_on_unseen_table": round(row["model_psnr_on_unseen_table"], 4), "model_psnr_on_backdrop": round(row["model_psnr_on_backdrop"], 4)}), flush=True)
for v, s in scores.items():
    print(f"onset {v[0]}, opacity power {v[1]}: all {np.mean(s):.3f}")
