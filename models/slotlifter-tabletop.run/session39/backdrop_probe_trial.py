"""Session 39 trial: the backdrop probe's colour against the true backdrop colour. python THIS CKPT NSCENES (val; a file without decoder.surface_colour)."""
import sys
from pathlib import Path
import numpy as np
sys.path.insert(0, "tools")
import slotlifter_node.model.slotlifter as sl
from psnr_ceiling import ModelRenderer
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir

seen = []
orig = sl.backdrop_colour
def spy(depth, far, colours, valid):
    out = orig(depth, far, colours, valid)
    seen.append(out.detach().numpy()[0])
    return out
sl.backdrop_colour = spy
data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
ids = read_dataset_index(data).splits["val"][:int(sys.argv[2])]
for i, sid in enumerate(ids):
    meta = read_scene_meta(scene_dir(data, sid))
    views = {c.name: (c, read_view(scene_dir(data, sid), c)) for c in meta.cameras}
    sources = [views[c.name][1] for c in meta.source_cameras]
    seen.clear()
    renderer.novel_views(i, meta)
    bd = np.concatenate([v.rgb[np.isnan(v.depth)] for v in sources]) / 255.0
    frac = np.mean([np.isnan(v.depth).mean() for v in sources])
    print(sid, "src backdrop frac", round(float(frac), 3), "true", np.round(bd.mean(0), 3) if len(bd) else None, "probe", np.round(seen[0], 3), "n probes", len(seen))
