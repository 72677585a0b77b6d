"""Session 59 trial: the depth-mesh crossing searched over a wider stretch of each ray than the band search's window
(`searched_distances` as SlotLifter._measured_surface reads it, replaced: WINDOW either side of the rendered distance, the
search's step), the band search as shipped. Prints tools/psnr_ceiling.py's per-scene lines (model_psnr) for
session55/paired_psnr.py. python THIS CKPT START STOP WINDOW"""
import dataclasses
import sys
from pathlib import Path
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means
import slotlifter_node.model.slotlifter as slotlifter
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir

window = float(sys.argv[4])
searched = slotlifter.searched_distances
slotlifter.searched_distances = lambda rendered, search: searched(rendered, dataclasses.replace(search, window=window))
data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
ids = read_dataset_index(data).splits["val"]
name = f"window {window}"
scores = {name: {c: [] for c in TRIAL_COLUMNS}}
for index in range(int(sys.argv[2]), int(sys.argv[3])):
    add_trial_row(scores[name], data, ids[index], read_scene_meta(scene_dir(data, ids[index])), renderer, index)
    print(f"{ids[index]} {name}:{scores[name]['model_psnr'][-1]:.3f}", flush=True)
print_trial_means(scores, int(sys.argv[2]), int(sys.argv[3]))
