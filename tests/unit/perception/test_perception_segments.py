"""Objects from slots and measured depth together (`perception.segments`), on the analytic scene.

`KnownSceneModel` stands in for the learned model (see perception_scene.py); its slot map
`slot_of_instance` lets a test give two spheres one slot, as an under-trained model does.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from perception_scene import (
    SCENE_BOX,
    SEPARATED,
    TOUCHING,
    KnownSceneModel,
    frame_set,
    ring_cameras,
)

from slotlifter_node.model.presets import PRESETS
from slotlifter_node.perception import Perception, PerceptionConfig
from slotlifter_node.perception.baseline import BaselineConfig, ClusteringBaseline
from slotlifter_node.perception.segments import (
    SegmentConfig,
    _claimed_slot_per_voxel,
    _merge_small_parts,
)

PRESET = PRESETS["tabletop-small"]


def best_iou(result, truth: dict[str, np.ndarray], instance: int) -> float:
    """The highest mask IoU over all cameras together any published object reaches on `instance`."""
    def iou(obj):
        inter = sum((obj.masks[name] & (labels == instance)).sum() for name, labels in truth.items())
        union = sum((obj.masks[name] | (labels == instance)).sum() for name, labels in truth.items())
        return inter / union
    return max((iou(obj) for obj in result.objects), default=0.0)


def test_touching_objects_that_one_cluster_merges_are_parted_by_their_slots():
    cameras = ring_cameras(96)
    frames, truth = frame_set(TOUCHING, cameras)
    result = Perception(KnownSceneModel(TOUCHING), PRESET, PerceptionConfig(), SCENE_BOX).process(frames)
    merged = ClusteringBaseline(BaselineConfig(), SCENE_BOX).process(frames)

    assert len(merged.objects) == 1  # the geometry alone cannot part them
    assert len(result.objects) == 2 and sorted(obj.slot for obj in result.objects) == [1, 2]
    assert best_iou(result, truth, 1) > 0.85 and best_iou(result, truth, 2) > 0.85
    for obj in result.objects:
        assert all(np.all(result.labels[name][mask] == obj.track_id) for name, mask in obj.masks.items())


def test_a_slot_that_holds_two_separate_objects_gives_one_object_each():
    cameras = ring_cameras(96)
    frames, truth = frame_set(SEPARATED, cameras)
    model = KnownSceneModel(SEPARATED)
    model.slot_of_instance = np.array([0, 1, 1, 2])  # spheres 1 and 2 share slot 1
    result = Perception(model, PRESET, PerceptionConfig(), SCENE_BOX).process(frames)
    slots_only = Perception(model, PRESET, PerceptionConfig(depth_segments=False), SCENE_BOX).process(frames)

    assert len(slots_only.objects) == 2
    assert sorted(obj.slot for obj in result.objects) == [1, 1, 2]
    assert all(best_iou(result, truth, instance) > 0.85 for instance in (1, 2, 3))
    # each object's cloud is one sphere's, not both
    assert all(np.ptp(obj.points[:, 0]) < 0.11 for obj in result.objects)


def test_without_depth_from_every_camera_the_pipeline_keeps_one_object_per_slot():
    """Two separate spheres share a slot: with depth from all cameras they would be two objects."""
    cameras = ring_cameras(96)
    frames, _ = frame_set(SEPARATED, cameras)
    frames.frames["cam1"] = dataclasses.replace(frames.frames["cam1"], depth=None)
    model = KnownSceneModel(SEPARATED)
    model.slot_of_instance = np.array([0, 1, 1, 2])
    result = Perception(model, PRESET, PerceptionConfig(), SCENE_BOX).process(frames)
    assert sorted(obj.slot for obj in result.objects) == [1, 2]


def test_a_cluster_goes_to_the_slots_with_a_real_share_of_it():
    votes = np.array([[0.9, 0.1, 0.0], [0.8, 0.2, 0.0], [0.2, 0.7, 0.1], [0.1, 0.2, 0.7]])  # shares 0.5, 0.3, 0.2
    assert list(_claimed_slot_per_voxel(votes, 0.25)) == [0, 0, 1, 1]  # slot 2 holds too little: its voxel goes to 1
    assert list(_claimed_slot_per_voxel(votes, 0.15)) == [0, 0, 1, 2]
    assert list(_claimed_slot_per_voxel(votes, 0.6)) == [0, 0, 0, 0]  # no slot reaches it: the largest takes all
    assert list(_merge_small_parts(np.array([0, 0, 0, 1, 2, 2]), 2)) == [0, 0, 0, 0, 2, 2]


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="min_slot_share"):
        SegmentConfig(min_slot_share=0.0)
    with pytest.raises(ValueError, match="attach_radius"):
        SegmentConfig(attach_radius=-1.0)
