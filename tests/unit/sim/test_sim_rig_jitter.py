"""Rig randomisation (issue 9.1): camera count, distances, focal lengths vary within their ranges."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slotlifter_node.geometry.rig import load_rig
from slotlifter_sim.config import NovelViews, RigJitter
from slotlifter_sim.rig_jitter import jitter_rig, novel_cameras

RIG = Path(__file__).resolve().parents[3] / "calibration" / "rigs" / "sim-tabletop-4cam.yaml"


def test_jittered_rigs_stay_in_range_and_differ():
    rig, jitter = load_rig(RIG), RigJitter()
    base_focal = rig.cameras[0].K[0, 0]
    azimuths = []
    for seed, count in zip(range(12), [3, 4, 5, 6] * 3):
        jittered = jitter_rig(rig, count, np.random.default_rng(seed), jitter)
        assert jittered.camera_names == tuple(f"cam{i}" for i in range(count))
        for camera in jittered.cameras:
            centre, aim = camera.center, camera.cam_to_world[:3, 2]
            # the optical axis passes near the table centre (the aim point is jittered)
            closest = centre + (-centre @ aim) * aim
            assert np.linalg.norm(closest[:2]) < jitter.target_jitter * 1.5
            slack = jitter.target_jitter * np.sqrt(2)
            assert jitter.distance_range[0] - slack <= np.linalg.norm(centre) <= jitter.distance_range[1] + slack
            assert abs(camera.K[0, 0] / base_focal - 1) <= jitter.focal_scale + 1e-9
            elevation = np.degrees(np.arcsin(-aim[2]))
            assert jitter.elevation_range_deg[0] - 3 <= elevation <= jitter.elevation_range_deg[1] + 3
        azimuths.append(np.degrees(np.arctan2(jittered.cameras[0].center[1], jittered.cameras[0].center[0])))
    assert np.std(azimuths) > 30  # the whole rig turns


def test_same_generator_same_rig():
    rig = load_rig(RIG)
    a = jitter_rig(rig, 5, np.random.default_rng(7))
    b = jitter_rig(rig, 5, np.random.default_rng(7))
    for x, y in zip(a.cameras, b.cameras):
        assert x.cam_to_world.tobytes() == y.cam_to_world.tobytes() and x.K.tobytes() == y.K.tobytes()


def test_novel_views_are_on_the_upper_hemisphere():
    template = load_rig(RIG).cameras[0]
    views = NovelViews()
    for camera in novel_cameras(template, 20, np.zeros(3), np.random.default_rng(0), views):
        distance = np.linalg.norm(camera.center)
        elevation = np.degrees(np.arcsin(camera.center[2] / distance))
        assert views.distance_range[0] <= distance <= views.distance_range[1]
        assert views.elevation_range_deg[0] <= elevation <= views.elevation_range_deg[1]
        np.testing.assert_array_equal(camera.K, template.K)
