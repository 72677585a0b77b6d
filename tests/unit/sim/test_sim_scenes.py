"""Tabletop scenes: deterministic, resting on the table, no interpenetration, some touching."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from slotlifter_sim.config import SHAPES, SceneConfig
from slotlifter_sim.scenes import make_scene

SEEDS = range(30)


@pytest.fixture(scope="module")
def scenes():
    return [make_scene(seed) for seed in SEEDS]


def test_same_seed_same_scene_other_seed_other_scene():
    a, b, c = make_scene(3), make_scene(3), make_scene(4)
    assert [o.shape for o in a.objects] == [o.shape for o in b.objects]
    for x, y in zip(a.objects, b.objects):
        assert x.pose.tobytes() == y.pose.tobytes() and x.mesh.vertices.tobytes() == y.mesh.vertices.tobytes()
    assert a.planes[0].texture.tobytes() == b.planes[0].texture.tobytes()
    assert [o.pose.tobytes() for o in a.objects] != [o.pose.tobytes() for o in c.objects]


def test_objects_rest_on_the_table_inside_the_workspace_at_robot_scale(scenes):
    config = SceneConfig()
    for seed, scene in zip(SEEDS, scenes):
        assert config.min_objects <= len(scene.objects) <= config.max_objects
        assert [o.object_id for o in scene.objects] == list(range(1, len(scene.objects) + 1))
        for obj in scene.objects:
            bounds = obj.world_mesh().bounds
            assert abs(bounds[0, 2]) < 1e-9, (seed, obj.shape)
            assert np.all(np.abs(bounds[:, :2]) <= config.placement_half_extent + 1e-9)
            assert config.min_size * 0.3 <= np.max(obj.mesh.extents) <= config.max_size + 1e-9, (seed, obj.shape)


def test_no_interpenetration_and_touching_happens(scenes):
    touching = 0
    for seed, scene in zip(SEEDS, scenes):
        objects = scene.objects
        manager = trimesh.collision.CollisionManager()
        for obj in objects:
            manager.add_object(str(obj.object_id), obj.mesh, transform=obj.pose)
        assert not manager.in_collision_internal(), seed
        touching += manager.min_distance_internal() < 5e-4
    assert touching >= 10  # touch_probability 0.35 per object: most scenes have a touching pair


def test_every_shape_and_both_table_kinds_occur(scenes):
    assert {o.shape for s in scenes for o in s.objects} == set(SHAPES)
    plain = [np.ptp(s.planes[0].texture.reshape(-1, 3), axis=0).max() == 0 for s in scenes]
    assert any(plain) and not all(plain)
