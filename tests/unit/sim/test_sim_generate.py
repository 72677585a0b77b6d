"""`slotlifter sim generate` end to end: files, splits, same bytes, resumption, settings guard."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

from slotlifter_node.cli import sim as sim_cli
from slotlifter_node.data.format import read_dataset_index, read_scene, read_scene_meta, scene_dir
from slotlifter_node.geometry.rig import load_rig
from slotlifter_sim.config import GenerateConfig
from slotlifter_sim.generate import generate_dataset, rerender

RIG = str(Path(__file__).resolve().parents[3] / "calibration" / "rigs" / "sim-tabletop-4cam.yaml")


def _cli(*argv: str) -> int:
    parser = argparse.ArgumentParser()
    sim_cli.add_parser(parser.add_subparsers())
    args = parser.parse_args(["sim", *argv])
    return args.func(args)


def _generate(out: Path, workers: int = 1, views: str = "3-5") -> int:
    return _cli("generate", "--rig", RIG, "--scenes", "4", "--views-per-scene", views, "--novel-views", "2", "--size", "32", "--out", str(out), "--seed", "5", "--workers", str(workers), "--max-objects", "4")


def _all_bytes(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def test_generate_writes_a_loadable_split_data_set(tmp_path):
    assert _generate(tmp_path / "d") == 0
    index = read_dataset_index(tmp_path / "d")
    assert index.complete and index.image_size == (32, 32)
    assert [len(index.splits[s]) for s in ("train", "val", "test")] == [2, 1, 1]
    counts = set()
    for scene_id in sum(index.splits.values(), ()):
        record = read_scene(scene_dir(tmp_path / "d", scene_id))
        sources, novel = record.meta.source_cameras, record.meta.novel_cameras
        assert 3 <= len(sources) <= 5 and len(novel) == 2
        counts.add(len(sources))
        assert 1 <= len(record.meta.objects) <= 4
        for camera in record.meta.cameras:
            view = record.views[camera.name]
            assert view.rgb.shape == (32, 32, 3) and camera.width == 32
            assert set(np.unique(view.instance)) <= {0} | {o.object_id for o in record.meta.objects}
    assert len(counts) > 1  # rig jitter is on by default: the number of source views varies


def test_workers_do_not_change_the_bytes_and_resumption_keeps_finished_scenes(tmp_path):
    _generate(tmp_path / "one", workers=1)
    _generate(tmp_path / "two", workers=2)
    reference = _all_bytes(tmp_path / "one")
    assert reference == _all_bytes(tmp_path / "two")

    finished = scene_dir(tmp_path / "two", "000001") / "cam0.rgb.png"
    finished.write_bytes(b"kept, because its scene is finished")
    unfinished = scene_dir(tmp_path / "two", "000002")
    (unfinished / "scene.yaml").unlink()
    (unfinished / "cam0.rgb.png").write_bytes(b"half-written")
    _generate(tmp_path / "two", workers=1)
    assert finished.read_bytes() == b"kept, because its scene is finished"
    assert _all_bytes(unfinished) == {k.split("/", 2)[2]: v for k, v in reference.items() if k.startswith("scenes/000002/")}


def test_resuming_with_other_settings_is_refused(tmp_path):
    _generate(tmp_path / "d", views="3")
    with pytest.raises(ValueError, match="views_per_scene"):
        _generate(tmp_path / "d", views="4")


def test_without_jitter_the_rig_cameras_are_used_and_rerender_reproduces_a_scene(tmp_path):
    config = GenerateConfig(rig_path=RIG, scenes=1, size=24, views_per_scene=(4, 4), novel_views=1, rig_jitter=False, workers=1)
    generate_dataset(config, tmp_path, progress=False)
    record = read_scene(scene_dir(tmp_path, "000000"))
    rig_poses = [c.cam_to_world for c in load_rig(RIG).cameras]
    for camera, pose in zip(record.meta.source_cameras, rig_poses):
        np.testing.assert_allclose(camera.cam_to_world, pose)
    meta = read_scene_meta(scene_dir(tmp_path, "000000"))
    again = rerender(tmp_path, meta, meta.cameras)
    for name, view in again.items():
        np.testing.assert_array_equal(view.rgb, record.views[name].rgb)
        np.testing.assert_array_equal(view.instance, record.views[name].instance)
