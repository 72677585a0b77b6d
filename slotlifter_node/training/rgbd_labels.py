"""Pseudo-labels from RGB-D alone: region growing over every camera's depth points, cut where the colour changes.

Why: the model's own refined segmentation (`training.pseudo_labels`) merges a third of the small
objects and loses another third (model card, session 27), and self-training on it taught the
model those merges. A scene's measured depth and colour, fused over all its cameras, separate
objects better: points above the table that lie within `link_distance` of each other and differ
in chromaticity by less than `chromaticity_step` belong to one segment (region growing on an
RGB-D cloud, as PCL's `RegionGrowingRGB`). One cloud for all cameras gives every camera the
same segment ids, which the label matching of `pseudo_label_loss` needs per scene. No ground
truth and no model are used; it needs depth, as the rig's cameras (OAK stereo, the simulator) deliver.

Limits: chromaticity separates the simulator's one-colour objects; textured real objects would
fall apart into their colour patches, and touching objects of one colour stay merged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from slotlifter_node.geometry.camera import Camera
from slotlifter_node.perception.clouds import points_from_z_depth


@dataclass(frozen=True)
class RgbdSegmentation:
    """Region-growing parameters. Chosen on train scenes 0-29 of the 64x64 tabletop data against
    their instance images (model card, session 28; source / novel views): per-view FG-ARI 0.970 /
    0.965 at these values; link 1 cm 0.941 / 0.956, 3 cm 0.968 / 0.964; a chromaticity step of
    0.08 the same as 0.1; without the colour cut 0.767 / 0.747."""

    link_distance: float = 0.02
    """Points closer than this (metres) may join one segment."""
    chromaticity_step: float = 0.1
    """Largest difference of (r, g) / (r + g + b) between joined neighbours."""
    min_height: float = 0.004
    """Points lower than this above the world's z = 0 plane (the data format's table top) are table, metres."""
    min_points: int = 10
    """Segments of fewer points (over all cameras) are left to the background."""


def segment_rgbd(
    cameras: Sequence[Camera], images: Sequence[np.ndarray], depths: Sequence[np.ndarray], config: RgbdSegmentation
) -> list[np.ndarray]:
    """Segment one scene from all its cameras at once.

    cameras[i] sees images[i] (H, W, 3) uint8 and depths[i] (H, W) float z-depth in metres (NaN
    or 0 = no surface). Returns per camera an (H, W) uint8 segment id: 0 = table, background or
    a segment under `min_points`, 1.. the segments, largest first, the same id in every camera.
    """
    points, colours, owners = [], [], []
    for index, (camera, image, depth) in enumerate(zip(cameras, images, depths, strict=True)):
        if image.shape[:2] != depth.shape:
            raise ValueError(f"camera {camera.name!r}: image {image.shape[:2]} and depth {depth.shape} differ in size")
        world, valid = points_from_z_depth(camera, depth)
        above = np.nonzero(valid & (world[:, 2] > config.min_height))[0]
        points.append(world[above])
        colours.append(image.reshape(-1, 3)[above].astype(np.float64))
        owners.append(np.stack([np.full(len(above), index), above], axis=1))
    segment = _grow_regions(np.concatenate(points), np.concatenate(colours), config)
    owner = np.concatenate(owners)
    labels = [np.zeros(depth.size, dtype=np.uint8) for depth in depths]
    for index, label in enumerate(labels):
        mine = owner[:, 0] == index
        label[owner[mine, 1]] = segment[mine]
    return [label.reshape(depth.shape) for label, depth in zip(labels, depths)]


def _grow_regions(points: np.ndarray, colours: np.ndarray, config: RgbdSegmentation) -> np.ndarray:
    """points (N, 3) metres, colours (N, 3) 0-255 -> (N,) segment ids, 0 for segments under min_points."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.uint8)
    chromaticity = colours[:, :2] / np.maximum(colours.sum(axis=1, keepdims=True), 1.0)
    pairs = cKDTree(points).query_pairs(config.link_distance, output_type="ndarray")
    similar = np.linalg.norm(chromaticity[pairs[:, 0]] - chromaticity[pairs[:, 1]], axis=1) < config.chromaticity_step
    pairs = pairs[similar]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points), len(points)))
    _, component = connected_components(graph, directed=False)
    sizes = np.bincount(component)
    kept = [c for c in np.argsort(-sizes, kind="stable") if sizes[c] >= config.min_points]
    if len(kept) > 255:
        raise ValueError(f"RGB-D segmentation found {len(kept)} segments; uint8 labels hold 255 (raise min_points)")
    segment_of = np.zeros(len(sizes), dtype=np.uint8)
    segment_of[kept] = np.arange(1, len(kept) + 1)
    return segment_of[component]
