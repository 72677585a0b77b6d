"""Per-object point clouds: back-projection, clean-up in open3d, boxes and the table plane.

Everything here is metric and in the world frame. The learned pipeline (`pipeline.py`) and the
RANSAC+DBSCAN baseline (`baseline.py`) both end in `object_result`, so that the benchmark
compares clouds that went through the same clean-up and box fitting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from slotlifter_node.config_checks import require_positive
from slotlifter_node.frames import ObjectResult
from slotlifter_node.geometry.camera import Camera


@dataclass(frozen=True)
class CloudConfig:
    """How a raw fused cloud is cleaned (open3d)."""

    voxel_size: float = 0.004
    """Voxel edge for down-sampling, metres (points in one voxel are averaged)."""
    outlier_neighbors: int = 16
    """Neighbours looked at by the statistical outlier removal."""
    outlier_std_ratio: float = 2.0
    """A point is an outlier beyond this many standard deviations of the mean neighbour distance."""
    plane_distance: float = 0.006
    """RANSAC inlier distance of the table-plane fit, metres."""
    plane_iterations: int = 200
    """RANSAC iterations of the table-plane fit."""

    def __post_init__(self) -> None:
        require_positive(self, "voxel_size", "outlier_std_ratio", "plane_distance")
        for name in ("outlier_neighbors", "plane_iterations"):
            if getattr(self, name) < 1:
                raise ValueError(f"CloudConfig.{name} must be at least 1, got {getattr(self, name)}")


@dataclass(frozen=True, eq=False)
class Cloud:
    """A coloured point cloud with a confidence per point.

    points: (N, 3) float64 metres, world frame.
    colors: (N, 3) uint8 RGB.
    confidence: (N,) float32 in [0, 1].
    """

    points: np.ndarray
    colors: np.ndarray
    confidence: np.ndarray

    def __len__(self) -> int:
        return len(self.points)

    @staticmethod
    def concatenate(clouds: list["Cloud"]) -> "Cloud":
        if not clouds:
            return Cloud(np.zeros((0, 3)), np.zeros((0, 3), np.uint8), np.zeros(0, np.float32))
        return Cloud(*(np.concatenate([getattr(c, f) for c in clouds]) for f in ("points", "colors", "confidence")))

    def select(self, keep: np.ndarray) -> "Cloud":
        return Cloud(self.points[keep], self.colors[keep], self.confidence[keep])


@dataclass(frozen=True, eq=False)
class PlaneFit:
    """plane: (4,) a, b, c, d with a x + b y + c z + d = 0 and unit normal; inliers: (N,) bool."""

    plane: np.ndarray
    inliers: np.ndarray

    @property
    def inlier_ratio(self) -> float:
        return float(self.inliers.mean()) if self.inliers.size else 0.0


def points_along_rays(camera: Camera, distances: np.ndarray) -> np.ndarray:
    """Every pixel of `camera` (row-major) pushed out along its ray: (H*W,) metres -> (H*W, 3)."""
    origins, directions = camera.pixel_rays()
    return origins + directions * distances.reshape(-1, 1)


def points_from_z_depth(camera: Camera, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A metric z-depth image (H, W) -> world points (H*W, 3) and a validity mask (H*W,).

    z-depth is measured along the optical axis, so each ray's length is z / cos(angle to the axis).
    """
    origins, directions = camera.pixel_rays()
    cos_to_axis = directions @ camera.cam_to_world[:3, 2]
    z = depth.reshape(-1).astype(np.float64)
    valid = np.isfinite(z) & (z > 0)
    distances = np.where(valid, z, 0.0) / cos_to_axis
    return origins + directions * distances[:, None], valid


def voxel_groups(points: np.ndarray, voxel_size: float) -> tuple[np.ndarray, np.ndarray]:
    """Voxel down-sampling that also says which voxel each input point went to.

    points: (N, 3). Returns voxel centroids (M, 3) and voxel_of_point (N,) int in [0, M). The
    same voxels and centroids as open3d's `voxel_down_sample` (a test checks it), in numpy,
    because reading open3d's per-voxel trace back into Python took 0.19 s of a 0.29 s postprocess
    (cProfile, one 4-camera 128x128 frame set with measured depth).
    """
    if len(points) == 0:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    cells = np.floor((points - (points.min(axis=0) - voxel_size)) / voxel_size).astype(np.int64)
    extent = cells.max(axis=0) + 1
    keys = (cells[:, 0] * extent[1] + cells[:, 1]) * extent[2] + cells[:, 2]  # one integer per voxel
    _, voxel_of_point = np.unique(keys, return_inverse=True)
    counts = np.bincount(voxel_of_point).astype(np.float64)
    centroids = np.stack([np.bincount(voxel_of_point, points[:, axis]) for axis in range(3)], axis=1) / counts[:, None]
    return centroids, voxel_of_point


def height_above_plane(points: np.ndarray, plane: np.ndarray, viewpoints: np.ndarray) -> np.ndarray:
    """(N,) signed distance of points (N, 3) from plane (4,), positive on the side of the
    viewpoints (V, 3): cameras look down on the table, so their side is "above"."""
    height = points @ plane[:3] + plane[3]
    return -height if np.mean(viewpoints @ plane[:3] + plane[3]) < 0 else height


def euclidean_clusters(points: np.ndarray, eps: float, min_points: int, min_size: int) -> np.ndarray:
    """DBSCAN (open3d) on points (N, 3): (N,) cluster ids 0..n-1, largest first, -1 for noise and
    for clusters of fewer than `min_size` points."""
    labels = np.full(len(points), -1)
    if len(points) >= min_points:
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
        labels = np.asarray(cloud.cluster_dbscan(eps, min_points))
    result = np.full(len(labels), -1)
    valid = labels >= 0
    if not valid.any():
        return result
    sizes = np.bincount(labels[valid])
    for new_label, old_label in enumerate(old for old in np.argsort(-sizes, kind="stable") if sizes[old] >= min_size):
        result[labels == old_label] = new_label
    return result


def label_images(shapes: dict[str, tuple[int, int]], objects) -> dict[str, np.ndarray]:
    """camera -> (H, W) uint16 track ids of `objects` (`ObjectResult`s) painted by their masks; 0 elsewhere."""
    labels = {name: np.zeros(shape, dtype=np.uint16) for name, shape in shapes.items()}
    for obj in objects:
        for name, mask in obj.masks.items():
            labels[name][mask] = obj.track_id
    return labels


def clean_cloud(cloud: Cloud, config: CloudConfig) -> Cloud:
    """Voxel down-sampling (colours and confidences averaged per voxel), then outlier removal."""
    if len(cloud) == 0:
        return cloud
    centroids, voxel_of_point = voxel_groups(cloud.points, config.voxel_size)
    counts = np.bincount(voxel_of_point, minlength=len(centroids)).astype(np.float64)
    colors = np.stack([np.bincount(voxel_of_point, cloud.colors[:, c], len(centroids)) for c in range(3)], axis=1)
    confidence = np.bincount(voxel_of_point, cloud.confidence, len(centroids)) / counts
    down = Cloud(centroids, np.round(colors / counts[:, None]).astype(np.uint8), confidence.astype(np.float32))
    if len(down) <= config.outlier_neighbors:
        return down
    _, kept = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(down.points)).remove_statistical_outlier(
        config.outlier_neighbors, config.outlier_std_ratio
    )
    return down.select(np.asarray(kept, dtype=np.int64))


def fit_plane(points: np.ndarray, config: CloudConfig) -> PlaneFit:
    """RANSAC plane through (N, 3) points (open3d segment_plane); N < 3 gives no inliers."""
    if len(points) < 3:
        return PlaneFit(np.array([0.0, 0.0, 1.0, 0.0]), np.zeros(len(points), dtype=bool))
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    plane, inlier_indices = cloud.segment_plane(config.plane_distance, 3, config.plane_iterations)
    inliers = np.zeros(len(points), dtype=bool)
    inliers[np.asarray(inlier_indices, dtype=np.int64)] = True
    return PlaneFit(np.asarray(plane, dtype=np.float64), inliers)


def object_result(
    track_id: int, slot: int, cloud: Cloud, masks: dict[str, np.ndarray], confidence: float
) -> ObjectResult:
    """Package a cleaned cloud and its per-camera masks with centroid and oriented box (open3d)."""
    box_center, box_extent, box_rotation = _oriented_box(cloud.points)
    return ObjectResult(
        track_id=track_id,
        slot=slot,
        points=cloud.points.astype(np.float32),
        colors=cloud.colors,
        point_confidence=cloud.confidence.astype(np.float32),
        masks=masks,
        centroid=cloud.points.mean(axis=0) if len(cloud) else np.zeros(3),
        box_center=box_center,
        box_extent=box_extent,
        box_rotation=box_rotation,
        confidence=float(confidence),
        visible_cameras=tuple(name for name, mask in masks.items() if mask.any()),
    )


def _oriented_box(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(center, extent, rotation) of the oriented bounding box of (N, 3) points."""
    if len(points) < 4:
        center = points.mean(axis=0) if len(points) else np.zeros(3)
        extent = np.ptp(points, axis=0) if len(points) else np.zeros(3)
        return center, extent, np.eye(3)
    # robust=True jitters degenerate (e.g. one flat face seen) inputs so that qhull does not fail
    box = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points)).get_oriented_bounding_box(robust=True)
    return np.asarray(box.center).copy(), np.asarray(box.extent).copy(), np.asarray(box.R).copy()
