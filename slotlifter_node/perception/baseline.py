"""What a robotics user would do instead of a learned model: table removal plus clustering.

Fuse the (here: ground-truth) depth of all cameras into one cloud inside the workspace, fit the
table plane by RANSAC, keep what stands above it and split that into objects by DBSCAN (all in
open3d). It returns the same `SceneObjects` as `Perception`, through the same cloud clean-up,
box fitting and tracker, so that the benchmark compares like with like. Objects that touch
share a DBSCAN cluster: that is the weakness the learned pipeline is meant to fix.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from slotlifter_node.frames import FrameSet, SceneObjects
from slotlifter_node.geometry.camera import Camera
from slotlifter_node.geometry.scene_box import SceneBox
from slotlifter_node.perception.clouds import (
    Cloud,
    CloudConfig,
    clean_cloud,
    euclidean_clusters,
    fit_plane,
    height_above_plane,
    label_images,
    object_result,
    points_from_z_depth,
    voxel_groups,
)
from slotlifter_node.perception.inputs import PerceptionInputError, validate_frame_set
from slotlifter_node.perception.tracking import Detection, Tracker, TrackingConfig


@dataclass(frozen=True)
class BaselineConfig:
    """RANSAC + DBSCAN parameters.

    Chosen on 6 tuning scenes (held-out seeds 100-105, disjoint from the benchmark's): DBSCAN eps
    8 mm (twice the 4 mm voxel) gave overlap F 0.966, 12 mm 0.925 (neighbours merge), 6 mm 0.66
    (objects fall apart); min_height 3-6 mm made no difference.
    """

    plane_distance: float = 0.008
    """RANSAC inlier distance of the table plane, metres."""
    min_height: float = 0.004
    """Points closer than this to the table plane count as table, metres."""
    cluster_eps: float = 0.008
    """DBSCAN neighbourhood radius, metres."""
    cluster_min_points: int = 8
    """DBSCAN core-point neighbour count (voxels)."""
    min_cluster_voxels: int = 25
    """Clusters with fewer voxels are noise, not objects."""
    cloud: CloudConfig = field(default_factory=CloudConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)


@dataclass(frozen=True, eq=False)
class _FusedDepth:
    """All cameras' valid depth pixels inside the workspace.

    cloud: (N,) points with colours; camera_index, pixel_index: (N,) where each point came from.
    """

    cloud: Cloud
    camera_index: np.ndarray
    pixel_index: np.ndarray
    cameras: list[Camera]


class ClusteringBaseline:
    """Plane removal + DBSCAN on the depth that comes with each frame (RGB-D or simulator)."""

    def __init__(self, config: BaselineConfig, scene_box: SceneBox) -> None:
        self.config = config
        self.scene_box = scene_box
        self.tracker = Tracker(config.tracking)

    def process(self, frame_set: FrameSet) -> SceneObjects:
        start = time.perf_counter()
        validate_frame_set(frame_set, max_views=None)
        fused = self._fuse_depth(frame_set)
        table_side, object_labels = self._segment(fused)
        clusters = [np.flatnonzero(object_labels == label) for label in range(object_labels.max() + 1)]
        clouds = [clean_cloud(fused.cloud.select(members), self.config.cloud) for members in clusters]
        kept = [index for index, cloud in enumerate(clouds) if len(cloud)]
        track_ids = self.tracker.update([Detection(clouds[i].points) for i in kept], frame_set.sequence, frame_set.stamp_ns)
        objects = tuple(
            object_result(track_id, index + 1, clouds[index], _pixel_masks(fused, clusters[index]), 1.0)
            for track_id, index in zip(track_ids, kept)
        )
        table = np.flatnonzero(table_side)
        background = object_result(0, 0, clean_cloud(fused.cloud.select(table), self.config.cloud), _pixel_masks(fused, table), 1.0)
        return SceneObjects(
            objects=objects,
            background=background if len(background.points) else None,
            labels=label_images({camera.name: (camera.height, camera.width) for camera in fused.cameras}, objects),
            stamp_ns=frame_set.stamp_ns,
            sequence=frame_set.sequence,
            frame_id=frame_set.frame_id,
            missing_cameras=frame_set.missing_cameras,
            timings={"postprocess": time.perf_counter() - start},
        )

    def _fuse_depth(self, frame_set: FrameSet) -> _FusedDepth:
        clouds, camera_index, pixel_index, cameras = [], [], [], []
        for index, (name, frame) in enumerate(frame_set.frames.items()):
            if frame.depth is None:
                raise PerceptionInputError(f"frame set {frame_set.sequence}, camera {name!r}: the baseline needs depth")
            height, width = frame.depth.shape
            camera = frame.camera if (frame.camera.height, frame.camera.width) == (height, width) else frame.camera.resized(width, height)
            if frame.image.shape[:2] != (height, width):
                raise PerceptionInputError(f"frame set {frame_set.sequence}, camera {name!r}: depth and image sizes differ")
            points, valid = points_from_z_depth(camera, frame.depth)
            valid &= self.scene_box.contains(points)
            keep = np.flatnonzero(valid)
            colors = np.asarray(frame.image).reshape(-1, 3)[keep]
            clouds.append(Cloud(points[keep], colors.astype(np.uint8), np.ones(len(keep), np.float32)))
            camera_index.append(np.full(len(keep), index))
            pixel_index.append(keep)
            cameras.append(camera)
        return _FusedDepth(Cloud.concatenate(clouds), np.concatenate(camera_index), np.concatenate(pixel_index), cameras)

    def _segment(self, fused: _FusedDepth) -> tuple[np.ndarray, np.ndarray]:
        """Per point: on the table (bool) and object cluster label (-1 = none)."""
        labels = np.full(len(fused.cloud), -1)
        if len(fused.cloud) < 3:
            return np.zeros(len(fused.cloud), dtype=bool), labels
        voxels, voxel_of_point = voxel_groups(fused.cloud.points, self.config.cloud.voxel_size)
        plane = fit_plane(voxels, CloudConfig(plane_distance=self.config.plane_distance)).plane
        height = height_above_plane(voxels, plane, np.stack([camera.center for camera in fused.cameras]))
        above = np.flatnonzero(height > self.config.min_height)
        voxel_labels = np.full(len(voxels), -1)
        voxel_labels[above] = euclidean_clusters(voxels[above], self.config.cluster_eps, self.config.cluster_min_points, self.config.min_cluster_voxels)
        table = np.abs(height) <= self.config.plane_distance
        return table[voxel_of_point], voxel_labels[voxel_of_point]


def _pixel_masks(fused: _FusedDepth, members: np.ndarray) -> dict[str, np.ndarray]:
    masks = {}
    for index, camera in enumerate(fused.cameras):
        mask = np.zeros(camera.height * camera.width, dtype=bool)
        mask[fused.pixel_index[members][fused.camera_index[members] == index]] = True
        masks[camera.name] = mask.reshape(camera.height, camera.width)
    return masks
