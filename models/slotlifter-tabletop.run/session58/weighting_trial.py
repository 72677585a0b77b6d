"""Session 58 trial: novel-view PSNR by region of the shipped file with decoder.surface_source_view_weighting (k) and
decoder.surface_source_mean (share) changed, scene by scene. python THIS CKPT START STOP "k,share;k,share;..." (val indices)."""
import dataclasses
import sys
from pathlib import Path
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir

data = Path("data/tabletop-64")
checkpoint, start, stop = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
renderer = ModelRenderer(checkpoint, data, "val")
shipped = renderer.model.config
variants = {"as shipped": (shipped.decoder.surface_source_view_weighting, shipped.decoder.surface_source_mean)}
variants |= {f"k {k} share {s}": (float(k), float(s)) for k, s in (v.split(",") for v in sys.argv[4].split(";"))}
scores = {name: {c: [] for c in TRIAL_COLUMNS} for name in variants}
ids = read_dataset_index(data).splits["val"]
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    for name, (k, share) in variants.items():
        decoder = dataclasses.replace(shipped.decoder, surface_source_view_weighting=k, surface_source_mean=share)
        renderer.model.config = dataclasses.replace(shipped, decoder=decoder)
        add_trial_row(scores[name], data, ids[index], meta, renderer, index)
        print(name, ids[index], round(scores[name]["model_psnr"][-1], 3), flush=True)
print_trial_means(scores, start, stop)
