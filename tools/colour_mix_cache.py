"""Scoring variants of the colour's mix with the source pixels at the found surface (`decoder.surface_source_mean`,
`surface_source_view_weighting`) from caches of a file's novel-view renders, without rendering again. A cache is a list
of dicts per novel view, as the record scripts session58/cache_surface_mean.py and session61/cache_bicubic.py write
them: scene, view, rgb [H*W, 3] (the file's final colour), found [H*W], seen [V, H*W], cosine [V, H*W], colour reads
[V, H*W, 3] (e.g. "colours", bilinear), background [H, W] (the background slot's probability).

    from colour_mix_cache import score_variants   (with tools/ on sys.path)
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import torch

import psnr_ceiling as pc
from slotlifter_node.data.format import read_scene_meta, read_view, scene_dir
from slotlifter_node.training.metrics import paired_difference, psnr

REGIONS = ("all", "object", "seen_table", "unseen_table", "backdrop")


def weighted_mean(colours: torch.Tensor, seen: torch.Tensor, cosine: torch.Tensor, k: float) -> torch.Tensor:
    """colours [V, N, 3], seen, cosine [V, N] -> [N, 3], as measured_depth.mean_source_colour."""
    closeness = cosine.float().masked_fill(~seen, float("-inf"))
    weight = seen.float() * torch.exp(k * (closeness - closeness.amax(0, keepdim=True).clamp_min(-1.0))).nan_to_num(0.0)
    return (colours.float() * weight[..., None]).sum(0) / weight.sum(0).clamp_min(1e-12)[:, None]


def score_variants(cache: list[dict], variants: dict[str, Callable[[dict], torch.Tensor]], data: Path) -> dict[str, dict[str, list[float]]]:
    """{variant: function(entry) -> rgb [H*W, 3]} -> {variant: {region: PSNR per scene}} (per image, then per scene;
    regions as tools/psnr_ceiling.py's, NaN-skipping)."""
    views_of: dict[str, list[dict]] = {}
    for entry in cache:
        views_of.setdefault(entry["scene"], []).append(entry)
    scores = {name: {region: [] for region in REGIONS} for name in variants}
    for scene_id, entries in views_of.items():
        meta = read_scene_meta(scene_dir(data, scene_id))
        cameras = {camera.name: camera for camera in meta.cameras}
        sources = [(camera, read_view(scene_dir(data, scene_id), camera)) for camera in meta.source_cameras]
        per = {name: {region: [] for region in REGIONS} for name in variants}
        for entry in entries:
            view = read_view(scene_dir(data, scene_id), cameras[entry["view"]])
            regions = pc.view_ceiling(sources, cameras[entry["view"]], view, 0.02).regions
            for name, mix in variants.items():
                rgb = mix(entry).clamp(0, 1).numpy().reshape(*view.depth.shape, 3)
                per[name]["all"].append(psnr(torch.from_numpy(rgb), torch.from_numpy(view.rgb / 255.0)))
                for region, mask in regions.items():
                    per[name][region].append(pc._region_psnr(rgb, view, mask))
        for name in variants:
            for region, values in per[name].items():
                scores[name][region].append(float(np.nanmean(values)) if np.isfinite(values).any() else float("nan"))
    return scores


def print_scores(scores: dict[str, dict[str, list[float]]], baseline: str) -> None:
    """Each variant's means by region and its PSNR paired per scene against `baseline`'s."""
    base = dict(enumerate(scores[baseline]["all"]))
    for name, values in scores.items():
        scenes, _, _, diff, error, higher = paired_difference(base, dict(enumerate(values["all"])))
        print(f"{name}: " + ", ".join(f"{r} {np.nanmean(v):.3f}" for r, v in values.items())
              + f"; all {diff:+.3f} (se {error:.3f}, {higher} of {scenes} higher)")
