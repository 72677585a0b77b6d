"""Object ids that survive from one frame set to the next.

The model's slot order is arbitrary per frame set, so ids come from geometry alone: each new
detection is matched to a live track by the Hungarian method (scipy) on a cost mixing 3D overlap
(IoU of occupied voxels) and centroid distance. Unmatched detections open new tracks; tracks
not seen for a while retire. Track id 0 is the background's and never handed out here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from slotlifter_node.config_checks import require_positive

_INFEASIBLE = 1e6


@dataclass(frozen=True)
class TrackingConfig:
    """Matching and retirement rules of the tracker."""

    overlap_voxel: float = 0.01
    """Voxel edge (metres) at which two clouds' occupancy is compared for the 3D IoU."""
    max_centroid_distance: float = 0.08
    """Centroids farther apart than this (metres) match only if their clouds overlap."""
    min_overlap: float = 0.05
    """Voxel IoU above which a pair may match whatever its centroid distance."""
    overlap_weight: float = 0.5
    """Weight of (1 - IoU) in the matching cost; the rest goes to the normalised centroid distance."""
    retire_after_frame_sets: int = 10
    """A track unseen for more than this many frame sets retires."""
    retire_after_s: float = 5.0
    """A track unseen for more than this many seconds retires."""

    def __post_init__(self) -> None:
        require_positive(self, "overlap_voxel", "max_centroid_distance", "retire_after_s")
        if not 0.0 <= self.overlap_weight <= 1.0 or not 0.0 <= self.min_overlap <= 1.0:
            raise ValueError("TrackingConfig.overlap_weight and min_overlap must lie in [0, 1]")
        if self.retire_after_frame_sets < 0:
            raise ValueError("TrackingConfig.retire_after_frame_sets must be >= 0")


@dataclass(frozen=True, eq=False)
class Detection:
    """What the tracker needs of one object: points (N, 3) metres, world frame."""

    points: np.ndarray

    @property
    def centroid(self) -> np.ndarray:
        return self.points.mean(axis=0)


@dataclass
class _Track:
    track_id: int
    centroid: np.ndarray
    voxels: np.ndarray  # sorted unique int64 voxel keys
    last_sequence: int
    last_stamp_ns: int


class Tracker:
    """Assigns persistent ids to per-frame-set detections; one instance per camera rig."""

    def __init__(self, config: TrackingConfig = TrackingConfig()) -> None:
        self.config = config
        self._tracks: list[_Track] = []
        self._next_id = 1

    @property
    def live_track_ids(self) -> tuple[int, ...]:
        return tuple(track.track_id for track in self._tracks)

    def update(self, detections: Sequence[Detection], sequence: int, stamp_ns: int) -> tuple[int, ...]:
        """Track ids (>= 1) for `detections`, in their order; updates and retires tracks."""
        self._retire(sequence, stamp_ns)
        voxels = [self._voxel_keys(d.points) for d in detections]
        centroids = [d.centroid for d in detections]
        matches = self._match(voxels, centroids)
        ids = []
        for index in range(len(detections)):
            track = matches.get(index)
            if track is None:
                track = _Track(self._next_id, centroids[index], voxels[index], sequence, stamp_ns)
                self._next_id += 1
                self._tracks.append(track)
            else:
                track.centroid, track.voxels = centroids[index], voxels[index]
                track.last_sequence, track.last_stamp_ns = sequence, stamp_ns
            ids.append(track.track_id)
        return tuple(ids)

    def _match(self, voxels: list[np.ndarray], centroids: list[np.ndarray]) -> dict[int, _Track]:
        """Detection index -> the live track it continues (Hungarian on the gated cost)."""
        if not voxels or not self._tracks:
            return {}
        cost = np.array([[self._cost(v, c, track) for track in self._tracks] for v, c in zip(voxels, centroids)])
        rows, cols = linear_sum_assignment(cost)
        return {r: self._tracks[c] for r, c in zip(rows, cols) if cost[r, c] < _INFEASIBLE}

    def _cost(self, voxels: np.ndarray, centroid: np.ndarray, track: _Track) -> float:
        overlap = _voxel_iou(voxels, track.voxels)
        distance = float(np.linalg.norm(centroid - track.centroid))
        if overlap < self.config.min_overlap and distance > self.config.max_centroid_distance:
            return _INFEASIBLE
        normalised_distance = min(distance / self.config.max_centroid_distance, 1.0)
        weight = self.config.overlap_weight
        return weight * (1.0 - overlap) + (1.0 - weight) * normalised_distance

    def _retire(self, sequence: int, stamp_ns: int) -> None:
        max_gap_ns = self.config.retire_after_s * 1e9
        self._tracks = [
            track
            for track in self._tracks
            if sequence - track.last_sequence <= self.config.retire_after_frame_sets
            and stamp_ns - track.last_stamp_ns <= max_gap_ns
        ]

    def _voxel_keys(self, points: np.ndarray) -> np.ndarray:
        # 21 bits per axis holds +-10 km at 1 cm: far more than any workspace
        cells = np.floor(np.asarray(points, dtype=np.float64) / self.config.overlap_voxel).astype(np.int64) + (1 << 20)
        return np.unique((cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2])


def _voxel_iou(a: np.ndarray, b: np.ndarray) -> float:
    if a.size == 0 or b.size == 0:
        return 0.0
    shared = np.intersect1d(a, b, assume_unique=True).size
    return shared / (a.size + b.size - shared)
