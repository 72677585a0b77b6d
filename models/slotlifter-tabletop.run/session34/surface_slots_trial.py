"""Session 34's trial (not part of the package): the model's slot field at the measured surface.

Each pixel's mask is rendered along a short segment (HALF_WIDTH either side) around the surface the
source views' measured depth puts on its ray (a source view's own measurement; for a novel view
`measured_surface_distance` from its rendered depth), instead of along the whole ray; pixels
without one keep the full render's masks. With `box`, the training's locality box is applied as
in training (object slots empty outside it). Reads the renders that
`tools/refinement_sweep.py --cache DIR` keeps (64 samples per ray, the session 33 file). `box:FLOOR` sets
the box's floor (model units) instead of the training's. HALF_WIDTH 0: whole rays from the data's near
to far, as evaluation renders them (POINTS samples), to see what the box alone does.

    python models/slotlifter-tabletop.run/session34/surface_slots_trial.py DIR START STOP HALF_WIDTH POINTS [box | box:FLOOR]
"""
import sys
from pathlib import Path

import torch

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.model.measured_depth import measured_surface_distance
from slotlifter_node.perception.mask_refinement import MaskRefinement
from slotlifter_node.training import metrics
from slotlifter_node.training.checkpoint import load_checkpoint
from slotlifter_node.types import LocalityBox, Rays

cache, lo, hi, half_width, points = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])
configure_cpu_runtime()
model, preset, _ = load_checkpoint(Path("models/slotlifter-tabletop.pt"), map_location="cpu")
model = model.eval().with_points_per_ray(points)
box = None
if sys.argv[6:]:
    _, _, floor = sys.argv[6].partition(":")
    box = LocalityBox(preset.train.background_box, float(floor) if floor else preset.train.background_floor)


def scores(pairs):
    return ([metrics.foreground_ari(t, l) for t, l in pairs], [metrics.adjusted_rand_index(t, l) for t, l in pairs],
            [metrics.matched_miou(t, l) for t, l in pairs])


per_scene = []
with torch.no_grad():
    for index in range(lo, hi):
        stored = torch.load(cache / f"{index:03d}.pt", weights_only=False)
        source = stored["source"]
        encoding = model.encode_scene(source)
        out = {"source": [], "novel": []}
        for view, prediction in stored["rendered"]:
            origins, directions = view.target.origins[None], view.target.directions[None]
            rendered = torch.from_numpy(prediction.depth).reshape(1, -1)
            if view.role == "source":  # the camera's own depth image, as distance along its rays
                distance = view.target.depth[None]
                found = distance.isfinite()
                distance = torch.where(found, distance, rendered)
            else:
                distance, found = measured_surface_distance(origins, directions, rendered, source, MaskRefinement().surface_search)
            rays = Rays(origins, directions, (distance - half_width).clamp_min(0.05), distance + half_width)
            if half_width == 0:
                rays, found = view.target.rays(preset.data.near, preset.data.far), torch.ones_like(found)
            segment = model.render_rays(encoding, rays, chunk_size=4096, with_colour=False, background_box=box).slot_probs[0]
            probs = torch.where(found[0][:, None], segment, prediction.slot_probs.flatten(1).T)
            truth = view.target.instance.numpy().reshape(view.height, view.width)
            out[view.role].append((truth, probs.argmax(1).numpy().reshape(view.height, view.width)))
        per_scene.append((scores(out["source"]), scores(out["novel"])))
        print(index, flush=True)
names = ("FG-ARI", "ARI", "mIoU", "NV-FG-ARI", "NV-ARI", "NV-mIoU")
values = [metrics.scene_average([s[role][m] for s in per_scene]) for role in (0, 1) for m in range(3)]
print(f"scenes {lo}-{hi - 1}, half width {half_width}, {points} points, box {box}:", ", ".join(f"{n} {v:.4f}" for n, v in zip(names, values)))
