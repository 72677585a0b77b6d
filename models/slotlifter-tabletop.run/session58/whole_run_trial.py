"""Session 58 trial: the background rays' search (decoder.background_free_space_neighbourhood's) taking the nearest
run of candidates that holds the first candidate the most source views agree with, the whole run (best match in it).
python THIS CKPT START STOP MD.py, MD.py made by `git show 5f2062c:slotlifter_node/model/measured_depth.py > MD.py &&
patch MD.py models/slotlifter-tabletop.run/session58/md-whole-run.diff`."""
import importlib.util
import sys
from pathlib import Path
from types import SimpleNamespace
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means
import slotlifter_node.model.slotlifter as sl
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir

spec = importlib.util.spec_from_file_location("md_whole_run", sys.argv[4])
md = importlib.util.module_from_spec(spec); spec.loader.exec_module(md)
data = Path("data/tabletop-64")
checkpoint, start, stop = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
renderer = ModelRenderer(checkpoint, data, "val")
original = sl.measured_surface_distance
state = {"on": False}


def search_for(origins, directions, rendered, source, search, chunk_size=4096, *, best_match=False):
    if state["on"] and search.free_space_neighbourhood == 2:
        fields = SimpleNamespace(**{f: getattr(search, f) for f in search.__dataclass_fields__}, most_views=True)
        return md.measured_surface_distance(origins, directions, rendered, source, fields, chunk_size, best_match=best_match)
    return original(origins, directions, rendered, source, search, chunk_size, best_match=best_match)


sl.measured_surface_distance = search_for
variants = {"as shipped": False, "whole run, background rays": True}
scores = {name: {c: [] for c in TRIAL_COLUMNS} for name in variants}
ids = read_dataset_index(data).splits["val"]
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    for name, on in variants.items():
        state["on"] = on
        add_trial_row(scores[name], data, ids[index], meta, renderer, index)
        print(name, ids[index], round(scores[name]["model_psnr"][-1], 3), flush=True)
print_trial_means(scores, start, stop)
