"""Session 59 trial: the colour's surface along a novel ray taken from the source views' depth meshes (mesh_ceiling.py's:
two triangles per 2x2 quad of each source view's measured depth, none across a silhouette, the ray's nearest hit by
open3d's RaycastingScene) instead of, or beside, the shipped search (SlotLifter._measured_surface, wrapped). Variants:
- "mesh": the mesh's hit wherever the ray hits one, the shipped search elsewhere;
- "mesh background": the hit on the rays the model renders as the background slot (probability over a half) only;
- "mesh unfound": the hit where the shipped search finds no surface only.
Novel-view PSNR by region (tools/psnr_ceiling.py's add_trial_row). python THIS CKPT START STOP ["VARIANT;..."] [TAU]"""
import sys
from pathlib import Path
import numpy as np
import open3d as o3d
import torch
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, scene_dir
from slotlifter_node.geometry.rays import camera_grid_rays, depth_points
from slotlifter_node.model.slotlifter import BACKGROUND_SLOT, SlotLifter

shipped = SlotLifter._measured_surface
TAU = float(sys.argv[5]) if len(sys.argv) > 5 else 0.03


def source_meshes(source, tau):
    """SourceViews (batch of one) -> a RaycastingScene of every source view's depth mesh (model units)."""
    origins, directions = camera_grid_rays(source.intrinsics, source.cam_to_world, *source.image_size)  # [1, V, H*W, 3]
    z = source.depth.to(directions.dtype)  # [1, V, H, W]
    points = depth_points(origins, directions, source.cam_to_world, z.flatten(2))[0]  # [V, H*W, 3]
    height, width = source.image_size
    index = np.arange(height * width).reshape(height, width)
    corners = [index[:-1, :-1], index[:-1, 1:], index[1:, :-1], index[1:, 1:]]
    scene = o3d.t.geometry.RaycastingScene()
    for v in range(points.shape[0]):
        if not bool(source.view_mask[0, v]):
            continue
        depth = z[0, v].numpy().reshape(-1)
        quad = np.stack([depth[c] for c in corners])
        with np.errstate(invalid="ignore"):
            keep = np.isfinite(quad).all(0) & (quad.max(0) <= (1 + tau) * quad.min(0))
        a, b, c, d = (k[keep] for k in corners)
        triangles = np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)]).astype(np.uint32)
        scene.add_triangles(o3d.core.Tensor(np.nan_to_num(points[v].numpy()).astype(np.float32)), o3d.core.Tensor(triangles))
    return scene


def mesh_hits(rays, source):
    """-> distance [B, R] along the rays to the nearest mesh hit (inf: none)."""
    scene = source_meshes(source, TAU)
    flat = torch.cat([rays.origins, rays.directions], -1).reshape(-1, 6).float().numpy()
    t = torch.from_numpy(scene.cast_rays(o3d.core.Tensor(flat))["t_hit"].numpy())
    return t.reshape(rays.origins.shape[:2])


def variant(where):
    def measured_surface(self, rays, rendered, source):
        distance, found = shipped(self, rays, rendered, source)
        hit = mesh_hits(rays, source)
        use = hit.isfinite() & where(rendered, found)
        return torch.where(use, hit.to(distance.dtype), distance), found | use
    return measured_surface


data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
start, stop = int(sys.argv[2]), int(sys.argv[3])
ids = read_dataset_index(data).splits["val"]
variants = {"as shipped": shipped, "mesh": variant(lambda rendered, found: True),
            "mesh background": variant(lambda rendered, found: rendered.slot_probs[..., BACKGROUND_SLOT - 1] > 0.5),
            "mesh unfound": variant(lambda rendered, found: ~found)}
if len(sys.argv) > 4 and sys.argv[4]:
    variants = {name: variants[name] for name in sys.argv[4].split(";")}
scores = {name: {c: [] for c in TRIAL_COLUMNS} for name in variants}
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    for name, search in variants.items():
        SlotLifter._measured_surface = search
        add_trial_row(scores[name], data, ids[index], meta, renderer, index)
    print(ids[index], " ".join(f"{name}:{scores[name]['model_psnr'][-1]:.3f}" for name in variants), flush=True)
print_trial_means(scores, start, stop)
