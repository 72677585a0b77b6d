"""Session 60 trial: with the depth-mesh crossing the seen table gains and the objects lose (session 59; counted
either way the objects lose 0.3 dB on val 40-49 against no mesh). Here the crossing is taken only on the rays a slot
probability says are background at least THRESHOLD (the rays the model renders as an object keep the band search's
surface); the shipped file, all else as shipped. Per-scene lines for session55/paired_psnr.py.
python THIS CKPT START STOP THRESHOLD"""
import sys
from pathlib import Path
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means
import slotlifter_node.model.slotlifter as slotlifter
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir

threshold = float(sys.argv[4])
shipped_surface = slotlifter.SlotLifter._measured_surface
shipped_crossing = slotlifter.mesh_crossing
rendered_background = []  # the ray's background probability, handed from the method to the crossing it calls


def background_only_crossing(origins, directions, distances, source, span):
    crossing, crossed = shipped_crossing(origins, directions, distances, source, span)
    return crossing, crossed & (rendered_background[-1] >= threshold)


def measured_surface(self, rays, rendered, source):
    rendered_background.append(rendered.slot_probs[..., slotlifter.BACKGROUND_SLOT - 1])
    try:
        return shipped_surface(self, rays, rendered, source)
    finally:
        rendered_background.pop()


slotlifter.mesh_crossing = background_only_crossing
slotlifter.SlotLifter._measured_surface = measured_surface
data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
ids = read_dataset_index(data).splits["val"]
name = f"background-{threshold:g}"
scores = {name: {c: [] for c in TRIAL_COLUMNS}}
for index in range(int(sys.argv[2]), int(sys.argv[3])):
    add_trial_row(scores[name], data, ids[index], read_scene_meta(scene_dir(data, ids[index])), renderer, index)
    print(f"{ids[index]} {name}:{scores[name]['model_psnr'][-1]:.3f}", flush=True)
print_trial_means(scores, int(sys.argv[2]), int(sys.argv[3]))
