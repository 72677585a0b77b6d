"""Session 56 trials: other ways to find the measured surface along a novel ray for the colour, against the shipped
search (`measured_surface_distance` with the file's decoder.surface_search); novel-view PSNR by region
(tools/psnr_ceiling.py's scene_row), paired per scene against "as shipped" when it runs too. Set by replacing
measured_surface_distance in slotlifter_node.model.slotlifter (the colour's search; PSNR reads no other), on a file
without decoder.background_free_space_neighbourhood. The variants:
- "surfel K": the ray intersected with the source views' measured points as discs of K times a pixel's footprint at
  their depth (the nearest hit; "layer": the mean of the hits within it behind the nearest); "guided K window W": the
  shipped search within W of that hit. A ray no surfel hits keeps the shipped search's answer.
- "oracle": the novel view's true depth wherever it has one (what a perfect search would give).
- "sharp free space [M]": the search's free-space test read at each view's nearest pixel, not the nearest of its 3x3
  pixels read bilinearly (margin M); "sharp 2 views": two views must say empty; "sharp 2x2": the nearest of the 2x2
  pixels a bilinear read takes (now `SurfaceSearch.free_space_neighbourhood` 2, with the image's border padded where
  this trial clamped it: val scene 40 the same to the third decimal).
- "segmented ...": that test on the rays the model renders as the background slot (its probability over a half, or
  0.8), the shipped search on the rest (now `decoder.background_free_space_neighbourhood`).
python THIS CKPT START STOP ["VARIANT;..."] (val scene indices; all the variants by default)."""
import dataclasses
import sys
from pathlib import Path
import numpy as np
import torch
import torch.nn.functional as F
sys.path.insert(0, "tools")
from psnr_ceiling import TRIAL_COLUMNS, ModelRenderer, add_trial_row, print_trial_means, surface_points
import slotlifter_node.model.measured_depth as measured_depth
import slotlifter_node.model.slotlifter as slotlifter
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir
from slotlifter_node.geometry.rays import camera_grid_rays, depth_points, in_image, project_points
from slotlifter_node.model.lifting import sample_maps

searched = slotlifter.measured_surface_distance


def surfels(source):
    """-> points [B, P, 3] and footprint radius [B, P] (model units; inf radius never: unmeasured points get radius -1)."""
    origins, directions = camera_grid_rays(source.intrinsics, source.cam_to_world, *source.image_size)  # [B, V, H*W, 3]
    z = source.depth.flatten(2).to(directions.dtype)  # [B, V, H*W]
    points = depth_points(origins, directions, source.cam_to_world, z)
    along_axis = (directions * source.cam_to_world[:, :, None, :3, 2]).sum(dim=-1)
    footprint = (z / along_axis) / source.intrinsics[:, :, None, 0, 0]  # distance over focal length: a pixel's width there
    valid = z.isfinite() & source.view_mask[:, :, None]
    return torch.nan_to_num(points).flatten(1, 2), footprint.masked_fill(~valid, -1.0).flatten(1, 2)


def surfel_distance(origins, directions, source, scale, layer, chunk=1024):
    """origins, directions [B, N, 3] -> distance [B, N] to the nearest surfel the ray passes within scale * footprint
    of (layer > 0: the mean distance of the hits within `layer` behind the nearest), and hit [B, N]."""
    points, footprint = surfels(source)
    radius2 = (scale * footprint) ** 2 * (footprint > 0)  # [B, P]
    distances, hits = [], []
    for i in range(0, origins.shape[1], chunk):
        o, d = origins[:, i : i + chunk], directions[:, i : i + chunk]  # [B, R, 3]
        t = d @ points.transpose(1, 2) - (o * d).sum(-1, keepdim=True)  # [B, R, P] along the ray
        rel2 = (points**2).sum(-1)[:, None] - 2 * o @ points.transpose(1, 2) + (o**2).sum(-1, keepdim=True)
        hit = (t > 0) & (rel2 - t**2 < radius2[:, None]) & (footprint[:, None] > 0)
        nearest = t.masked_fill(~hit, float("inf")).amin(dim=-1)  # [B, R]
        if layer > 0:
            in_layer = hit & (t < nearest[..., None] + layer)
            nearest = torch.where(in_layer.any(-1), (t * in_layer).sum(-1) / in_layer.sum(-1).clamp_min(1), nearest)
        distances.append(nearest)
        hits.append(hit.any(-1))
    return torch.cat(distances, 1), torch.cat(hits, 1)


def with_surfels(scale, layer):
    def measured_surface_distance(origins, directions, rendered, source, search, chunk_size=4096, *, best_match=False):
        distance, found = searched(origins, directions, rendered, source, search, chunk_size, best_match=best_match)
        surfel, hit = surfel_distance(origins, directions, source, scale, layer)
        return torch.where(hit, surfel.to(distance.dtype), distance), found | hit
    return measured_surface_distance


def surfel_guided(scale, window):
    """The shipped search, but within `window` either side of the surfel hit (where a surfel is hit and the search finds
    the surface there; the shipped search elsewhere)."""
    def measured_surface_distance(origins, directions, rendered, source, search, chunk_size=4096, *, best_match=False):
        distance, found = searched(origins, directions, rendered, source, search, chunk_size, best_match=best_match)
        surfel, hit = surfel_distance(origins, directions, source, scale, 0.0)
        centre = torch.where(hit, surfel.to(rendered.dtype), rendered)
        near, found_near = searched(origins, directions, centre, source, dataclasses.replace(search, window=window), chunk_size, best_match=best_match)
        use = hit & found_near
        return torch.where(use, near, distance), found | use
    return measured_surface_distance


def sharp_free_space(margin_override=None, views=1, support=1):
    """The shipped search, its free-space test read at the nearest pixel of each view (support 1; support 2: the
    nearest surface of the 2x2 pixels a bilinear read takes) - not the nearest surface of its 3x3 pixels read
    bilinearly, which leaves a pixel's halo beside every silhouette uncarved; margin_override for its margin; views:
    how many views must find the point in front of what they measured."""
    def free_space(points, source, margin, neighbourhood=3):  # neighbourhood: the shipped function's, unused here
        margin = margin if margin_override is None else margin_override
        depth = source.depth.to(points.dtype).nan_to_num(nan=-1.0e4)  # unmeasured: nothing in front
        if support == 1:
            (measured,), visible, z = sample_maps(points, source, [], nearest_maps=[depth[:, :, None]])
            measured = measured[..., 0]
        else:
            uv, z = project_points(points, source.intrinsics, source.cam_to_world)  # [B, V, N, 2]
            height, width = source.image_size
            visible = in_image(uv, z, height, width) & source.view_mask[..., None]
            lowest = -F.max_pool2d(F.pad(-depth.flatten(0, 1)[:, None], (0, 1, 0, 1), value=-1.0e4), 2, stride=1)  # [BV, 1, H, W]
            col = (uv[..., 0] - 0.5).floor().clamp(0, width - 1).long()
            row = (uv[..., 1] - 0.5).floor().clamp(0, height - 1).long()
            flat = lowest.reshape(*depth.shape[:2], -1)
            measured = flat.gather(-1, (row * width + col).flatten(2)).reshape(z.shape)
        return (visible & (z < measured - margin)).sum(dim=1) >= views

    def measured_surface_distance(origins, directions, rendered, source, search, chunk_size=4096, *, best_match=False):
        shipped, measured_depth.measured_free_space = measured_depth.measured_free_space, free_space
        try:
            return searched(origins, directions, rendered, source, search, chunk_size, best_match=best_match)
        finally:
            measured_depth.measured_free_space = shipped
    return measured_surface_distance


rendered_background = {}  # "probs": [B, R] the background slot's probability of the rays being recoloured


def remember_background(model):
    """Wraps model._with_measured_colour so that the search sees the rendered rays' background probability."""
    recolour = model._with_measured_colour

    def with_measured_colour(decoder, encoding, rays, t, rendered, *args):
        rendered_background["probs"] = rendered.slot_probs[..., 0]
        return recolour(decoder, encoding, rays, t, rendered, *args)
    model._with_measured_colour = with_measured_colour


def segmented(sharp, threshold=0.5):
    """The sharp free-space search's surface on the rays the model renders as background (probability over
    `threshold`), the shipped search's on the rest: the halo the shipped test leaves beside an object is the table's,
    while the sharp test carves an object's own rim."""
    def measured_surface_distance(origins, directions, rendered, source, search, chunk_size=4096, *, best_match=False):
        distance, found = searched(origins, directions, rendered, source, search, chunk_size, best_match=best_match)
        table, on_table = sharp(origins, directions, rendered, source, search, chunk_size, best_match=best_match)
        use = on_table & (rendered_background["probs"] > threshold)
        return torch.where(use, table, distance), found | use
    return measured_surface_distance


true_distances = {}  # by the view's camera centre (model units, rounded): the view's ground-truth distance per ray [H*W]


def oracle(origins, directions, rendered, source, search, chunk_size=4096, *, best_match=False):
    """The ground-truth surface (the novel view's true depth) wherever it has one: what a perfect search would give."""
    distance, found = searched(origins, directions, rendered, source, search, chunk_size, best_match=best_match)
    truth = true_distances[tuple(np.round(origins[0, 0].double().numpy(), 4))].to(distance.dtype)[None]
    known = truth.isfinite()
    return torch.where(known, truth, distance), found | known


def remember_true_distances(meta, index):
    """Fills true_distances for the novel views of val scene `index`."""
    true_distances.clear()
    cameras = {c.name: c for c in meta.cameras}
    for view in (v for v in renderer.dataset.full_scene(index).views if v.role == "novel"):
        rays = view.target.rays(renderer.dataset.near, renderer.dataset.far)
        truth = read_view(scene_dir(data, ids[index]), cameras[view.name])
        points = torch.from_numpy(meta.scene_box.points_to_model(surface_points(cameras[view.name], truth.depth))).double()
        distance = ((points - rays.origins[0].double()) * rays.directions[0].double()).sum(dim=-1)
        true_distances[tuple(np.round(rays.origins[0, 0].double().numpy(), 4))] = distance


data = Path("data/tabletop-64")
renderer = ModelRenderer(Path(sys.argv[1]), data, "val")
remember_background(renderer.model)
start, stop = int(sys.argv[2]), int(sys.argv[3])
ids = read_dataset_index(data).splits["val"]
variants = {"as shipped": searched, "surfel 0.7": with_surfels(0.7, 0.0), "surfel 0.7 layer 0.01": with_surfels(0.7, 0.01),
            "surfel 1.0": with_surfels(1.0, 0.0), "surfel 0.5": with_surfels(0.5, 0.0),
            "guided 0.7 window 0.05": surfel_guided(0.7, 0.05), "guided 1.0 window 0.1": surfel_guided(1.0, 0.1), "oracle": oracle,
            "sharp free space": sharp_free_space(), "sharp free space 0.02": sharp_free_space(0.02),
            "segmented sharp": segmented(sharp_free_space()), "segmented sharp 0.8": segmented(sharp_free_space(), 0.8),
            "sharp 2 views": sharp_free_space(views=2), "sharp 2x2": sharp_free_space(support=2),
            "segmented 2x2": segmented(sharp_free_space(support=2))}
if len(sys.argv) > 4:  # a choice of them, separated by ";"
    variants = {name: variants[name] for name in sys.argv[4].split(";")}
scores = {name: {c: [] for c in TRIAL_COLUMNS} for name in variants}
for index in range(start, stop):
    meta = read_scene_meta(scene_dir(data, ids[index]))
    remember_true_distances(meta, index)
    for name, search in variants.items():
        slotlifter.measured_surface_distance = search
        add_trial_row(scores[name], data, ids[index], meta, renderer, index)
    print(ids[index], " ".join(f"{name}:{scores[name]['model_psnr'][-1]:.3f}" for name in variants), flush=True)
print_trial_means(scores, start, stop)
