"""Session 58 trial: novel-view PSNR by region of a file with SurfaceSearch.most_views on the colour's search for every
ray ("every ray"), or only on the second search of the rays rendered as background ("background rays",
decoder.background_free_space_neighbourhood's). python THIS CKPT START STOP "VARIANT;..." (val indices). Needs the code of commit
5f2062c (SurfaceSearch.most_views, removed after this trial)."""
import dataclasses
import sys
from pathlib import Path
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means
import slotlifter_node.model.slotlifter as sl
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir

data = Path("data/tabletop-64")
checkpoint, start, stop = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
renderer = ModelRenderer(checkpoint, data, "val")
shipped = renderer.model.config
original = sl.measured_surface_distance
background_only = {"on": False}


def background_most_views(origins, directions, rendered, source, search, chunk_size=4096, *, best_match=False):
    # the background rule's search is the one with the 2x2 free-space test
    if background_only["on"] and search.free_space_neighbourhood == 2:
        search = dataclasses.replace(search, most_views=True)
    return original(origins, directions, rendered, source, search, chunk_size, best_match=best_match)


sl.measured_surface_distance = background_most_views
variants = {"as shipped": (False, False), "background rays": (False, True), "every ray": (True, False)}
variants = {name: variants[name] for name in ["as shipped", *sys.argv[4].split(";")]}
scores = {name: {c: [] for c in TRIAL_COLUMNS} for name in variants}
ids = read_dataset_index(data).splits["val"]
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    for name, (every, background) in variants.items():
        search = dataclasses.replace(shipped.decoder.surface_search, most_views=every)
        renderer.model.config = dataclasses.replace(shipped, decoder=dataclasses.replace(shipped.decoder, surface_search=search))
        background_only["on"] = background
        add_trial_row(scores[name], data, ids[index], meta, renderer, index)
        print(name, ids[index], round(scores[name]["model_psnr"][-1], 3), flush=True)
print_trial_means(scores, start, stop)
