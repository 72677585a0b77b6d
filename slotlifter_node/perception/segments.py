"""Objects from the slots and the measured geometry together.

The slots say which surfaces belong together; a depth image says exactly where the surfaces are
and which of them are connected. Where every camera delivers depth, the measured points above
the table are pooled over the cameras, voxelised and split into connected clusters (DBSCAN, as
`baseline.py` does). Each voxel collects the object-slot probabilities of the pixels that land in
it (smoothed over its neighbours). A cluster is then split among the slots that hold a real share
of it - touching objects, which a clustering alone merges - unless two parts have the same
chromaticity (the model's slots also split single objects, along their shading), and a slot
spread over separate clusters becomes one object per cluster. Masks follow from the pixels'
voxels, so a pixel's label agrees across cameras and with the cloud.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from slotlifter_node.config_checks import require_positive
from slotlifter_node.geometry.scene_box import SceneBox
from slotlifter_node.perception.clouds import (
    Cloud,
    euclidean_clusters,
    height_above_plane,
    voxel_groups,
)
from slotlifter_node.perception.depth import MeasuredDepth, nearest_resized


@dataclass(frozen=True)
class SegmentConfig:
    """How clusters of measured points and slots are combined.

    The clustering values are the baseline's; the rest were chosen with the shipped checkpoint
    on 10 tuning scenes that neither training nor the quality benchmark uses
    (`python benchmarks/tune_segments.py --scenes 10`, results/tune_segments.md, which also shows
    each step switched off).
    """

    min_height: float = 0.004
    """Measured points closer than this to the table plane are table, metres."""
    cluster_eps: float = 0.008
    """DBSCAN neighbourhood radius between voxels, metres (the baseline's tuned value)."""
    cluster_min_points: int = 8
    """DBSCAN core-point neighbour count (voxels)."""
    min_cluster_voxels: int = 25
    """Clusters with fewer voxels are noise, not objects."""
    min_slot_share: float = 0.15
    """A slot claims part of a cluster only if it holds this share of the cluster's slot votes."""
    vote_radius: float = 0.008
    """Each voxel's slot votes are summed with those of its neighbours within this radius, metres
    (0: its own votes only), so that a split follows the slots' regions, not single pixels."""
    min_segment_voxels: int = 10
    """A slot's part of a cluster smaller than this goes to the cluster's largest part."""
    same_colour_distance: float = 0.08
    """Two slots' parts of one cluster whose chromaticities (r, g, b) / (r + g + b) lie closer
    than this are one object: an under-trained model splits an object into its lit and its
    shaded side, which differ in brightness, not in hue (0: never merge)."""
    attach_radius: float = 0.02
    """Voxels left outside every cluster (DBSCAN noise: mostly pixels that see a surface at a
    grazing angle, whose points lie far apart) join the nearest object within this, metres."""

    def __post_init__(self) -> None:
        require_positive(self, "cluster_eps")
        if not 0.0 < self.min_slot_share <= 1.0 or self.vote_radius < 0 or self.min_height < 0:
            raise ValueError("SegmentConfig: min_slot_share must be in (0, 1], vote_radius and min_height >= 0")
        for name in ("attach_radius", "same_colour_distance"):
            if getattr(self, name) < 0:
                raise ValueError(f"SegmentConfig.{name} must be >= 0, got {getattr(self, name)}")


@dataclass(frozen=True, eq=False)
class MeasuredSlots:
    """One camera's measured depth with the label probabilities at its pixels.

    probs: (h'*w', K) label probabilities (`masks.label_probabilities`, 0 = background) at the
    depth pixels, zero for slots that may not make objects; native_shape: (H, W) of the camera's image, the size its masks are given at.
    """

    name: str
    measured: MeasuredDepth
    probs: np.ndarray
    native_shape: tuple[int, int]


@dataclass(frozen=True, eq=False)
class Segment:
    """One object before clean-up: its slot, raw cloud, per-camera native masks, confidence."""

    slot: int
    cloud: Cloud
    masks: dict[str, np.ndarray]
    confidence: float


@dataclass(frozen=True, eq=False)
class _Pooled:
    """The measured points above the table of all cameras: points (N, 3), object-slot
    probabilities (N, K-1), colours (N, 3); camera_index, pixel_index: (N,) where each came from."""

    points: np.ndarray
    probs: np.ndarray
    colors: np.ndarray
    camera_index: np.ndarray
    pixel_index: np.ndarray


def depth_segments(
    views: list[MeasuredSlots], plane: np.ndarray, workspace: SceneBox, voxel_size: float, config: SegmentConfig
) -> list[Segment]:
    """The objects of one frame set; plane (4,) is the table; points outside the workspace are
    ignored; voxel_size in metres."""
    pooled = _pool_above_table(views, plane, workspace, config.min_height)
    if len(pooled.points) == 0:
        return []
    voxels, voxel_of_point = voxel_groups(pooled.points, voxel_size)
    clusters = euclidean_clusters(voxels, config.cluster_eps, config.cluster_min_points, config.min_cluster_voxels)
    votes = np.stack([np.bincount(voxel_of_point, slot_probs, len(voxels)) for slot_probs in pooled.probs.T], axis=1)
    votes = _neighbour_sums(voxels, votes, config.vote_radius)
    colours = np.stack([np.bincount(voxel_of_point, channel, len(voxels)) for channel in pooled.colors.T.astype(np.float64)], axis=1)
    segment_of_voxel, segment_slots = _split_clusters(clusters, votes, colours, config)
    segment_of_voxel = _attach_strays(voxels, segment_of_voxel, config.attach_radius)
    segment_of_point = segment_of_voxel[voxel_of_point]
    return [_segment(pooled, views, segment_of_point == index, slot) for index, slot in enumerate(segment_slots)]


def _pool_above_table(views: list[MeasuredSlots], plane: np.ndarray, workspace: SceneBox, min_height: float) -> _Pooled:
    viewpoints = np.stack([view.measured.camera.center for view in views])
    parts = []
    for index, view in enumerate(views):
        measured = view.measured
        above = measured.valid & workspace.contains(measured.points) & (height_above_plane(measured.points, plane, viewpoints) > min_height)
        pixels = np.flatnonzero(above)
        parts.append((measured.points[pixels], view.probs[pixels, 1:], measured.colors[pixels], np.full(len(pixels), index), pixels))
    return _Pooled(*(np.concatenate(column) for column in zip(*parts)))


def _neighbour_sums(voxels: np.ndarray, votes: np.ndarray, radius: float) -> np.ndarray:
    """votes (M, S) per voxel plus the votes of every voxel within `radius` of it."""
    if radius <= 0 or len(voxels) < 2:
        return votes
    pairs = cKDTree(voxels).query_pairs(radius, output_type="ndarray")
    summed = votes.copy()
    np.add.at(summed, pairs[:, 0], votes[pairs[:, 1]])
    np.add.at(summed, pairs[:, 1], votes[pairs[:, 0]])
    return summed


def _split_clusters(clusters: np.ndarray, votes: np.ndarray, colours: np.ndarray, config: SegmentConfig) -> tuple[np.ndarray, list[int]]:
    """clusters (M,) (-1 = noise), votes (M, K-1), colours (M, 3) summed RGB per voxel -> segment
    per voxel (M,) (-1 = none) and each segment's slot (1..K-1)."""
    segment_of_voxel = np.full(len(clusters), -1)
    segment_slots: list[int] = []
    for cluster in range(clusters.max() + 1):
        members = np.flatnonzero(clusters == cluster)
        if not votes[members].any():
            continue  # no slot that may publish objects claims it
        slot_of_member = _claimed_slot_per_voxel(votes[members], config.min_slot_share)
        slot_of_member = _merge_small_parts(slot_of_member, config.min_segment_voxels)
        slot_of_member = _merge_same_colour(slot_of_member, colours[members], config.same_colour_distance)
        for slot in np.unique(slot_of_member):
            segment_of_voxel[members[slot_of_member == slot]] = len(segment_slots)
            segment_slots.append(int(slot) + 1)
    return segment_of_voxel, segment_slots


def _claimed_slot_per_voxel(votes: np.ndarray, min_share: float) -> np.ndarray:
    """votes (n, K-1) of one cluster's voxels -> (n,) object-slot index (0-based) of each voxel,
    chosen among the slots that hold at least `min_share` of the cluster's votes."""
    share = votes.sum(axis=0) / max(votes.sum(), 1e-12)
    claimed = np.flatnonzero(share >= min_share)
    if claimed.size == 0:
        claimed = np.array([int(share.argmax())])
    return claimed[votes[:, claimed].argmax(axis=1)]


def _merge_small_parts(slot_of_member: np.ndarray, min_voxels: int) -> np.ndarray:
    """Slots owning fewer than `min_voxels` voxels of the cluster hand them to its largest slot."""
    slots, counts = np.unique(slot_of_member, return_counts=True)
    small = slots[counts < min_voxels]
    return np.where(np.isin(slot_of_member, small), slots[counts.argmax()], slot_of_member)


def _merge_same_colour(slot_of_member: np.ndarray, colours: np.ndarray, max_distance: float) -> np.ndarray:
    """Each slot's part of a cluster, largest first, joins the first larger part whose
    chromaticity is within `max_distance` of its own; colours (n, 3) summed RGB per voxel."""
    slots, counts = np.unique(slot_of_member, return_counts=True)
    slots = slots[np.argsort(-counts, kind="stable")]
    totals = np.stack([colours[slot_of_member == slot].sum(axis=0) for slot in slots])
    chroma = totals / np.maximum(totals.sum(axis=1, keepdims=True), 1e-9)
    target = {}
    for index, slot in enumerate(slots):
        close = [other for other in range(index) if np.linalg.norm(chroma[index] - chroma[other]) < max_distance]
        target[slot] = target[slots[close[0]]] if close else slot
    return np.array([target[slot] for slot in slot_of_member], dtype=slot_of_member.dtype)


def _attach_strays(voxels: np.ndarray, segment_of_voxel: np.ndarray, radius: float) -> np.ndarray:
    """segment_of_voxel (M,) with -1 for voxels in no segment -> those within `radius` of a
    segment's voxel take its segment."""
    assigned, strays = np.flatnonzero(segment_of_voxel >= 0), np.flatnonzero(segment_of_voxel < 0)
    if radius <= 0 or not len(assigned) or not len(strays):
        return segment_of_voxel
    distance, nearest = cKDTree(voxels[assigned]).query(voxels[strays], distance_upper_bound=radius)
    attached = np.isfinite(distance)
    result = segment_of_voxel.copy()
    result[strays[attached]] = segment_of_voxel[assigned[nearest[attached]]]
    return result


def _segment(pooled: _Pooled, views: list[MeasuredSlots], members: np.ndarray, slot: int) -> Segment:
    """members (N,) bool over the pooled points; the point confidence is the slot's share of the
    point's object-slot probabilities."""
    probs = pooled.probs[members]
    confidence = (probs[:, slot - 1] / np.maximum(probs.sum(axis=1), 1e-12)).astype(np.float32)
    cloud = Cloud(pooled.points[members], pooled.colors[members], confidence)
    masks = {}
    for index, view in enumerate(views):
        camera = view.measured.camera
        mask = np.zeros(camera.height * camera.width, dtype=bool)
        mask[pooled.pixel_index[members & (pooled.camera_index == index)]] = True
        masks[view.name] = nearest_resized(mask.reshape(camera.height, camera.width), *view.native_shape)
    return Segment(slot, cloud, masks, float(confidence.mean()) if confidence.size else 0.0)
