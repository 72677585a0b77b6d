"""Session 40 trial: does the rendered surface of a novel ray lie outside the box of the source views' measured points
where the ray truly shows the backdrop, and inside it elsewhere? python THIS CKPT START STOP (val scene indices)."""
import sys
from pathlib import Path
import numpy as np
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import ModelRenderer, surface_points, view_ceiling
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir

data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
start, stop = int(sys.argv[2]), int(sys.argv[3])
ids = read_dataset_index(data).splits["val"]
margins = (0.0, 0.02, 0.05, 0.1)
totals = {}
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    views = {c.name: (c, read_view(scene_dir(data, ids[index]), c)) for c in meta.cameras}
    sources = [views[c.name] for c in meta.source_cameras]
    measured = np.concatenate([surface_points(c, v.depth) for c, v in sources])
    measured = measured[np.isfinite(measured).all(axis=1)]
    low, high = measured.min(axis=0), measured.max(axis=0)
    with torch.no_grad():
        rendered = renderer.novel_views(index, meta)
    for name, (_, points) in rendered.items():
        camera, view = views[name]
        regions = view_ceiling(sources, camera, view, 0.02).regions
        for margin in margins:
            outside = ((points < low - margin) | (points > high + margin)).any(axis=1)
            for region, mask in regions.items():
                flat = mask.reshape(-1)
                key = (margin, region)
                n, k = totals.get(key, (0, 0))
                totals[key] = (n + int(flat.sum()), k + int((outside & flat).sum()))
    print(ids[index], "box", np.round(low, 2), np.round(high, 2), flush=True)
for margin in margins:
    print(f"margin {margin} m: share of each region's pixels whose rendered surface is outside the measured box:",
          ", ".join(f"{region} {k / max(n, 1):.3f} (of {n})" for (m, region), (n, k) in totals.items() if m == margin))
