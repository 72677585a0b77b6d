"""Session 59 trial: the depth-mesh crossing (`measured_depth.mesh_crossing`, span TAU) for the colour's surface, except
where the shipped search (`SlotLifter._measured_surface`) found a surface in front of the crossing (by more than 0.01)
that no source view's mesh says is empty (a view has the point on one of its patches more than MARGIN in front of it):
there the shipped search's surface is taken as an object's rim, which the meshes lose (no patch spans a silhouette, so
each object's mesh stops half a pixel inside it). Variants "mesh" (the crossing wherever there is one) and
"rim MARGIN". Novel-view PSNR by region (tools/psnr_ceiling.py's add_trial_row).
python THIS CKPT START STOP "VARIANT;..." [TAU]"""
import sys
from pathlib import Path
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir
from slotlifter_node.model import measured_depth
from slotlifter_node.model.slotlifter import SlotLifter

shipped = SlotLifter._measured_surface
TAU = float(sys.argv[5]) if len(sys.argv) > 5 else 0.03


def crossing(self, rays, rendered):
    search = self.config.decoder.surface_search
    offsets = torch.arange(-search.window, search.window + search.step / 2, search.step)
    distances = (rendered.depth[..., None] + offsets).clamp_min(0.0)
    parts = [measured_depth.mesh_crossing(rays.origins[:, i : i + 1024], rays.directions[:, i : i + 1024], distances[:, i : i + 1024], self._source, TAU)
             for i in range(0, distances.shape[1], 1024)]
    return torch.cat([p[0] for p in parts], 1), torch.cat([p[1] for p in parts], 1)


def variant(margin):
    def measured_surface(self, rays, rendered, source):
        distance, found = shipped(self, rays, rendered, source)
        self._source = source
        mesh, crossed = crossing(self, rays, rendered)
        if margin is None:
            keep = torch.zeros_like(found)
        else:
            points = rays.origins + rays.directions * distance[..., None]
            behind, on_patch, _ = measured_depth._patch_offset(points, source, TAU)
            carved = (on_patch & (behind < -margin)).any(dim=1)
            keep = found & ~carved & (distance < mesh - 0.01)
        use = crossed & ~keep
        return torch.where(use, mesh.to(distance.dtype), distance), found | use
    return measured_surface


data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
start, stop = int(sys.argv[2]), int(sys.argv[3])
ids = read_dataset_index(data).splits["val"]
variants = {}
for name in sys.argv[4].split(";"):
    variants[name] = shipped if name == "as shipped" else variant(None if name == "mesh" else float(name.split()[1]))
scores = {name: {c: [] for c in TRIAL_COLUMNS} for name in variants}
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    for name, search in variants.items():
        SlotLifter._measured_surface = search
        add_trial_row(scores[name], data, ids[index], meta, renderer, index)
    print(ids[index], " ".join(f"{name}:{scores[name]['model_psnr'][-1]:.3f}" for name in variants), flush=True)
print_trial_means(scores, start, stop)
