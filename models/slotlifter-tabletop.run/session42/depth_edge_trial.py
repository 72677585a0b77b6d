"""Session 42 trial: novel-view PSNR (all, and by region: tools/psnr_ceiling.py's scene_row) of a file when its
`decoder.surface_search` (the measured-surface search of surface_colour, surface_source_mean and
backdrop_beyond_measured) reads each source view's depth and colour from the nearest pixel where its depth spans more
than `depth_edge` around the projection (`measured_mismatch`), and moves the found point to the zero of the mismatch
between its neighbours (`refine`), against the file as it is; paired per scene. Variants also try finer searches
(tolerance 0.008 / step 0.005 is what session 41 found for the mean alone).
python THIS CKPT START STOP ["VARIANT;..."] (val scene indices; the variants named below, all by default).
The outputs beside it were written while the variants were set by replacing SurfaceSearch in slotlifter_node.model.slotlifter
(before decoder.surface_search existed; the same search) and while a hole's rim was read from the nearest pixel unless
"rims bilinear" (measured_depth._depth_span then); refine-edge-val40-49.txt by its first four variants. (A first run,
stopped after val scenes 40-41, tried depth_edge 0.03 / 0.05 / 0.1 alone, rims nearest, no refine: scene 40 28.993 /
29.056 / 29.036 against 29.042; 41 29.952 / 30.021 / 30.160 against 29.998.)"""
import dataclasses
import sys
from pathlib import Path
import torch.nn.functional as F
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means
import slotlifter_node.model.measured_depth as measured_depth
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir

rims_bilinear_span = measured_depth._depth_span


def rims_nearest_span(depth):
    """As measured_depth._depth_span, but inf (an edge: read from the nearest pixel) where a neighbour measured nothing."""
    flat = depth.flatten(0, 1)[:, None]
    highest = F.max_pool2d(flat.nan_to_num(nan=float("inf")), 3, stride=1, padding=1)
    lowest = -F.max_pool2d(-flat.nan_to_num(nan=float("-inf")), 3, stride=1, padding=1)
    return (highest - lowest).unflatten(0, depth.shape[:2])


data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
shipped = renderer.model.config
start, stop = int(sys.argv[2]), int(sys.argv[3])
ids = read_dataset_index(data).splits["val"]
fine, finer, finest = {"tolerance": 0.008, "step": 0.005}, {"tolerance": 0.005, "step": 0.004}, {"tolerance": 0.003, "step": 0.0025}
edge = {"refine": True, "depth_edge": 0.1}
variants = {"as shipped": {}, "refine": {"refine": True}, "refine edge 0.1": edge | {"rims": "nearest"},
            "refine edge 0.1 fine": edge | fine | {"rims": "nearest"}, "refine edge 0.1 fine, rims bilinear": edge | fine,
            "refine edge 0.1 finer, rims bilinear": edge | finer, "refine edge 0.1 finest, rims bilinear": edge | finest,
            # "share": decoder.surface_source_mean instead of the file's (not a SurfaceSearch setting)
            "finest, share 0.5": edge | finest | {"share": 0.5}, "finest, share 0.4": edge | finest | {"share": 0.4}}
if len(sys.argv) > 4:  # a choice of them, separated by ";"
    variants = {name: variants[name] for name in sys.argv[4].split(";")}
scores = {name: {c: [] for c in TRIAL_COLUMNS} for name in variants}
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    for name, settings in variants.items():
        settings = dict(settings)
        measured_depth._depth_span = rims_nearest_span if settings.pop("rims", None) == "nearest" else rims_bilinear_span
        share = settings.pop("share", shipped.decoder.surface_source_mean)
        search = dataclasses.replace(shipped.decoder.surface_search, **settings)
        decoder = dataclasses.replace(shipped.decoder, surface_search=search, surface_source_mean=share)
        renderer.model.config = dataclasses.replace(shipped, decoder=decoder)
        add_trial_row(scores[name], data, ids[index], meta, renderer, index)
    print(ids[index], " ".join(f"{name}:{scores[name]['model_psnr'][-1]:.3f}" for name in variants), flush=True)
print_trial_means(scores, start, stop)
