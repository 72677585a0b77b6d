"""Session 59: how well the source views' measured depth alone gives a novel view's surface. Each source view's depth
map becomes a mesh (two triangles per 2x2 pixel quad, dropped where its corners' z-depth spans more than TAU of the
nearest: across a silhouette), and each novel ray takes its nearest hit of any view's mesh (open3d's RaycastingScene).
Printed per split range: the share of the seen table's and the objects' novel pixels whose hit lies more than 1 cm from
the true surface, and tools/psnr_ceiling.py's ceiling (the plain mean of the source pixels that see the point) at the
true surface and at the mesh's (no hit: the backdrop's colour). Data only, no model. python THIS SPLIT START STOP [TAU]"""
import sys
from pathlib import Path
import numpy as np
import open3d as o3d
import torch
sys.path.insert(0, "tools")
import psnr_ceiling as pc
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir


def depth_mesh(camera, depth, tau):
    """(H, W) z-depth (NaN = none) -> vertices (H*W, 3) world, triangles (T, 3) of the quads that span no silhouette."""
    height, width = depth.shape
    vertices = np.nan_to_num(pc.surface_points(camera, depth)).astype(np.float32)
    index = np.arange(height * width).reshape(height, width)
    corners = [index[:-1, :-1], index[:-1, 1:], index[1:, :-1], index[1:, 1:]]
    z = np.stack([depth.reshape(-1)[c] for c in corners])  # [4, H-1, W-1]
    keep = np.isfinite(z).all(0) & (np.nanmax(z, 0) <= (1 + tau) * np.nanmin(z, 0))
    a, b, c, d = (k[keep] for k in corners)
    return vertices, np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)]).astype(np.uint32)


def mesh_points(sources, camera, tau):
    """-> (H*W, 3) world points where the novel camera's rays first hit a source view's depth mesh (NaN: no hit)."""
    scene = o3d.t.geometry.RaycastingScene()
    for source_camera, source_view in sources:
        vertices, triangles = depth_mesh(source_camera, source_view.depth, tau)
        scene.add_triangles(o3d.core.Tensor(vertices), o3d.core.Tensor(triangles))
    origins, directions = camera.pixel_rays()
    rays = np.concatenate([origins, directions], 1).astype(np.float32)
    t = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)
    return np.where(np.isfinite(t)[:, None], origins + t[:, None] * directions, np.nan)


data = Path("data/tabletop-64")
split, start, stop = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
tau = float(sys.argv[4]) if len(sys.argv) > 4 else 0.03
rows = []
for sid in read_dataset_index(data).splits[split][start:stop]:
    meta = read_scene_meta(scene_dir(data, sid))
    views = {c.name: (c, read_view(scene_dir(data, sid), c)) for c in meta.cameras}
    sources = [views[c.name] for c in meta.source_cameras]
    per = []
    for camera, role in zip(meta.cameras, meta.roles):
        if role != "novel":
            continue
        view = views[camera.name][1]
        truth = pc.view_ceiling(sources, camera, view, 0.02)
        hits = mesh_points(sources, camera, tau)
        mesh = pc.view_ceiling(sources, camera, view, 0.02, points=hits)
        off = ~(np.linalg.norm(hits - pc.surface_points(camera, view.depth), axis=1) <= 0.01)  # NaN counts as off
        table, objects = truth.regions["seen_table"].reshape(-1), truth.regions["object"].reshape(-1)
        target = view.rgb.reshape(-1, 3) / 255.0
        def region(estimate, mask):
            return pc.psnr(torch.from_numpy(estimate.reshape(-1, 3)[mask]), torch.from_numpy(target[mask])) if mask.any() else np.nan
        per.append([truth.psnr, mesh.psnr, off[table].mean() if table.any() else np.nan, off[objects].mean() if objects.any() else np.nan,
                    region(truth.estimate, table), region(mesh.estimate, table), region(truth.estimate, objects), region(mesh.estimate, objects),
                    np.isnan(hits[:, 0])[table].mean() if table.any() else np.nan])
    rows.append(np.nanmean(per, axis=0))
    print(sid, " ".join(f"{v:.3f}" for v in rows[-1]), flush=True)
rows = np.array(rows)
d = rows[:, 1] - rows[:, 0]
print(f"{split} {start}-{stop} tau {tau}: ceiling at the true surface {rows[:, 0].mean():.3f} dB, at the mesh's {rows[:, 1].mean():.3f} "
      f"({d.mean():+.3f}, se {d.std(ddof=1) / np.sqrt(len(d)):.3f}); pixels > 1 cm off: seen table {np.nanmean(rows[:, 2]):.3f}, objects {np.nanmean(rows[:, 3]):.3f}; seen table {np.nanmean(rows[:, 4]):.3f} / {np.nanmean(rows[:, 5]):.3f} dB, objects {np.nanmean(rows[:, 6]):.3f} / {np.nanmean(rows[:, 7]):.3f} (true / mesh); seen table with no hit {np.nanmean(rows[:, 8]):.3f}")
