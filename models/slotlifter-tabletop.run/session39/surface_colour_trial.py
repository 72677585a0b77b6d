"""Session 39's trial: where along each novel-view ray should the colour be read?

    OMP_NUM_THREADS=2 python models/slotlifter-tabletop.run/session39/surface_colour_trial.py CKPT NSCENES

For the first NSCENES val scenes, every novel view is rendered by the checkpoint as it is (`own`:
volume rendering), and again with each ray's colour read at one point alone - the decoder's colour
of the sample nearest that point moved onto it, at full weight - where the point is:
`oracle` the true surface (ground-truth depth; an upper bound, not a method), `first` the first
point of the measured-surface search (session 34's pick for masks), `best` the point of least
measured mismatch in the first run of candidates (`best_match`, what `decoder.surface_colour`
ships), `closest*` the run nearest the rendered depth (`-edge05`: ignoring source pixels whose 3x3
measured depth spans more than 0.05 units), `slot-switch` closest-edge05 on rays the rendered
slots give the background and best on the others. Rays whose search finds nothing keep their own
colour. Prints PSNR by region (psnr_ceiling's regions) per variant, averaged over the novel views (4 a scene).
`decoder.surface_colour` is switched off in the loaded model (the overrides do the reading).
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, "tools")
import slotlifter_node.model.slotlifter as slotlifter_module  # noqa: E402
from psnr_ceiling import ModelRenderer, _region_psnr, view_ceiling  # noqa: E402
from slotlifter_node.data.format import read_dataset_index, read_scene_meta, read_view, scene_dir  # noqa: E402
from slotlifter_node.model.lifting import sample_maps  # noqa: E402
from slotlifter_node.model.measured_depth import SurfaceSearch, measured_free_space, measured_surface_distance  # noqa: E402

OVERRIDE: dict = {"t": None}
_stratified, _weights = slotlifter_module.stratified_samples, slotlifter_module.compositing_weights


def _samples(near, far, num_points, jitter, generator=None):
    """The sampler, with the sample nearest OVERRIDE["t"] [R] moved onto it (full views only)."""
    t = _stratified(near, far, num_points, jitter, generator)
    target = OVERRIDE["t"]
    if target is None or t.shape[1] != target.shape[0]:
        return t
    hit = target.isfinite() & (target > near[0]) & (target < far[0])
    index = (t[0] - target.nan_to_num(0)[:, None]).abs().argmin(dim=-1)
    t = t.clone()
    t[0, hit, index[hit]] = target[hit]
    OVERRIDE["index"], OVERRIDE["hit"] = index, hit
    return t


def _one_hot_weights(density, t, near, far, scale):
    w = _weights(density, t, near, far, scale)
    target = OVERRIDE["t"]
    if target is None or w.shape[1] != target.shape[0]:
        return w
    one_hot = F.one_hot(OVERRIDE["index"], w.shape[-1]).to(w.dtype)[None]
    return torch.where(OVERRIDE["hit"][None, :, None], one_hot, w)


slotlifter_module.stratified_samples, slotlifter_module.compositing_weights = _samples, _one_hot_weights


def closest_run(origins, directions, rendered, source, search: SurfaceSearch, edge: float | None = None):
    """The candidate run nearest the rendered distance, its point of least mismatch; edge: ignore
    source pixels whose 3x3 measured depth spans more than this. -> distance [B, N], found [B, N]."""
    offsets = torch.arange(-search.window, search.window + search.step / 2, search.step, dtype=rendered.dtype)
    distances = (rendered[..., None] + offsets).clamp_min(0.0)
    points = (origins[:, :, None] + directions[:, :, None] * distances[..., None]).flatten(1, 2)
    (measured,), visible, z = sample_maps(points, source, [source.depth[:, :, None]])
    if edge is not None:
        depth = source.depth.flatten(0, 1)[:, None].nan_to_num(nan=1e4)
        spread = (F.max_pool2d(depth, 3, 1, 1) + F.max_pool2d(-depth, 3, 1, 1)).unflatten(0, source.depth.shape[:2])
        (local,), _, _ = sample_maps(points, source, [spread])
        visible = visible & (local[..., 0] < edge)
    mismatch = (z - measured[..., 0]).abs().masked_fill(~visible | measured[..., 0].isnan(), float("inf")).min(dim=1).values
    candidate = (mismatch < search.tolerance) & ~measured_free_space(points, source, search.free_space_margin)
    candidate, mismatch = candidate.unflatten(1, distances.shape[1:]), mismatch.unflatten(1, distances.shape[1:])
    index = torch.arange(distances.shape[-1])
    seed = (distances - rendered[..., None]).abs().masked_fill(~candidate, float("inf")).argmin(dim=-1, keepdim=True)
    gap_before, gap_after = ~candidate & (index < seed), ~candidate & (index > seed)
    start = torch.where(gap_before.any(-1, keepdim=True), (gap_before * index).max(-1, keepdim=True).values + 1, 0)
    end = torch.where(gap_after.any(-1, keepdim=True), gap_after.to(torch.uint8).argmax(-1, keepdim=True), distances.shape[-1])
    pick = mismatch.masked_fill(~((index >= start) & (index < end)), float("inf")).argmin(dim=-1, keepdim=True)
    found = candidate.any(dim=-1)
    return torch.where(found, distances.gather(-1, pick)[..., 0], rendered), found


def _without_surface_colour(model: slotlifter_module.SlotLifter) -> slotlifter_module.SlotLifter:
    config = model.config
    plain = slotlifter_module.SlotLifter(dataclasses.replace(config, decoder=dataclasses.replace(config.decoder, surface_colour=False)))
    plain.load_state_dict(model.state_dict())
    return plain.eval()


def main() -> None:
    data, checkpoint, count = Path("data/tabletop-64"), Path(sys.argv[1]), int(sys.argv[2])
    renderer = ModelRenderer(checkpoint, data, "val")
    renderer.model = _without_surface_colour(renderer.model)
    scores: dict[str, dict[str, list[float]]] = {}
    for index, scene_id in enumerate(read_dataset_index(data).splits["val"][:count]):
        meta = read_scene_meta(scene_dir(data, scene_id))
        views = {c.name: (c, read_view(scene_dir(data, scene_id), c)) for c in meta.cameras}
        sources = [views[c.name] for c in meta.source_cameras]
        scene = renderer.dataset.full_scene(index)
        with torch.no_grad():
            encoding = renderer.model.encode_scene(scene.source.batched())
            for view in (v for v in scene.views if v.role == "novel"):
                camera, truth = views[view.name]
                regions = view_ceiling(sources, camera, truth, 0.02).regions | {"all": np.ones(truth.depth.shape, bool)}
                rays = view.target.rays(renderer.dataset.near, renderer.dataset.far)
                OVERRIDE["t"] = None
                own = renderer.model.render_rays(encoding, rays, chunk_size=4096)
                search, args = SurfaceSearch(), (rays.origins, rays.directions, own.depth, encoding.source)
                picks = {
                    "first": measured_surface_distance(*args, search),
                    "best": measured_surface_distance(*args, search, best_match=True),
                    "closest": closest_run(*args, search),
                    "closest-edge05": closest_run(*args, search, edge=0.05),
                }
                targets = {"own": None, "oracle": view.target.depth} | {name: torch.where(f[0], d[0], torch.nan) for name, (d, f) in picks.items()}
                table = torch.where(targets["closest-edge05"].isfinite(), targets["closest-edge05"], targets["closest"])
                targets["slot-switch"] = torch.where(own.slot_probs[0].argmax(-1) == 0, table, targets["best"])
                for name, target in targets.items():
                    OVERRIDE["t"] = target
                    rgb = (own if target is None else renderer.model.render_rays(encoding, rays, chunk_size=4096)).rgb[0].numpy().reshape(truth.rgb.shape)
                    for region, mask in regions.items():
                        scores.setdefault(name, {}).setdefault(region, []).append(_region_psnr(rgb, truth, mask))
                for name, (_, found) in picks.items():
                    scores.setdefault("found share", {}).setdefault(name, []).append(float(found.float().mean()))
        print(f"{scene_id} done", flush=True)
    regions = list(scores["own"])
    print("| variant | " + " | ".join(regions) + " |\n| --- |" + " --- |" * len(regions))
    for name, per in scores.items():
        if name != "found share":
            print(f"| {name} | " + " | ".join(f"{np.nanmean(per[r]):.2f}" for r in regions) + " |")
    print("found share: " + ", ".join(f"{name} {np.mean(v):.3f}" for name, v in scores["found share"].items()))


if __name__ == "__main__":
    main()
