"""The shared scene format: a written scene reads back equal, byte-stable, with clear errors."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from slotlifter_node.data.format import (
    DatasetFormatError,
    DatasetIndex,
    ObjectRecord,
    SceneMeta,
    SceneRecord,
    ViewImages,
    is_scene_complete,
    read_dataset_index,
    read_scene,
    write_dataset_index,
    write_scene,
)
from slotlifter_node.geometry.camera import Camera, look_at
from slotlifter_node.geometry.scene_box import SceneBox


def _record(seed: int = 0) -> SceneRecord:
    rng = np.random.default_rng(seed)
    K = np.array([[40.0, 0, 16], [0, 40.0, 12], [0, 0, 1]])
    cameras = (
        Camera("cam0", 32, 24, K, look_at([0.6, 0, 0.4], [0, 0, 0])),
        Camera("novel0", 32, 24, K, look_at([0, 0.7, 0.5], [0, 0, 0]), dist=[0.01, -0.002, 0, 0]),
    )
    views = {}
    for camera in cameras:
        depth = rng.uniform(0.3, 1.2, (24, 32)).astype(np.float32)
        depth[0, :5] = np.nan
        views[camera.name] = ViewImages(
            rgb=rng.integers(0, 256, (24, 32, 3), dtype=np.uint8),
            depth=depth,
            instance=rng.integers(0, 4, (24, 32), dtype=np.uint8),
        )
    pose = np.eye(4)
    pose[:3, 3] = [0.1, -0.05, 0.02]
    objects = (
        ObjectRecord(1, "box", {"x": 0.05, "y": 0.04, "z": 0.03}, (0.2, 0.5, 0.9), pose,
                     rng.normal(size=(8, 3)).astype(np.float32), rng.integers(0, 8, (12, 3)).astype(np.int32)),
    )
    meta = SceneMeta("000007", 7, cameras, ("source", "novel"), objects, SceneBox((0.0, 0.0, 0.1), 0.35))
    return SceneRecord(meta, views)


def test_scene_round_trip(tmp_path):
    record = _record()
    write_scene(tmp_path / "s", record)
    assert is_scene_complete(tmp_path / "s")
    back = read_scene(tmp_path / "s")
    assert back.meta.scene_id == "000007" and back.meta.roles == ("source", "novel")
    assert [c.name for c in back.meta.source_cameras] == ["cam0"]
    for camera, original in zip(back.meta.cameras, record.meta.cameras):
        np.testing.assert_array_equal(camera.K, original.K)
        np.testing.assert_array_equal(camera.cam_to_world, original.cam_to_world)
        np.testing.assert_array_equal(camera.dist, original.dist)
        view, expected = back.views[camera.name], record.views[camera.name]
        np.testing.assert_array_equal(view.rgb, expected.rgb)
        np.testing.assert_array_equal(view.instance, expected.instance)
        np.testing.assert_array_equal(np.isnan(view.depth), np.isnan(expected.depth))
        np.testing.assert_allclose(view.depth, expected.depth, atol=0.5e-3 + 1e-6)
    obj = back.meta.objects[0]
    np.testing.assert_array_equal(obj.vertices, record.meta.objects[0].vertices)
    np.testing.assert_array_equal(obj.faces, record.meta.objects[0].faces)
    np.testing.assert_array_equal(obj.pose, record.meta.objects[0].pose)
    assert obj.params == {"x": 0.05, "y": 0.04, "z": 0.03}
    assert back.meta.scene_box == SceneBox((0.0, 0.0, 0.1), 0.35)


def test_same_record_gives_same_bytes(tmp_path):
    write_scene(tmp_path / "a", _record())
    write_scene(tmp_path / "b", _record())
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "b").iterdir())
    for name in names:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def test_index_round_trip(tmp_path):
    index = DatasetIndex((64, 64), SceneBox((0.0, 0.0, 0.1), 0.35), {"train": ("000000", "000001"), "val": ("000002",), "test": ()}, {"seed": 3}, complete=False)
    write_dataset_index(tmp_path, index)
    back = read_dataset_index(tmp_path)
    assert back == index


def test_bad_files_name_file_and_field(tmp_path):
    write_scene(tmp_path / "s", _record())
    path = tmp_path / "s" / "scene.yaml"
    content = yaml.safe_load(path.read_text())
    content["cameras"][1]["K"][0][0] = float("nan")
    path.write_text(yaml.safe_dump(content))
    with pytest.raises(DatasetFormatError, match=r"scene\.yaml: camera 1: field 'K' contains NaN"):
        read_scene(tmp_path / "s")
    content["format_version"] = 99
    path.write_text(yaml.safe_dump(content))
    with pytest.raises(DatasetFormatError, match="format_version 99"):
        read_scene(tmp_path / "s")
    with pytest.raises(DatasetFormatError, match="dataset.yaml: file not found"):
        read_dataset_index(tmp_path / "nothing")


def test_view_with_wrong_shape_is_refused(tmp_path):
    record = _record()
    views = dict(record.views)
    views["cam0"] = ViewImages(views["cam0"].rgb[:10], views["cam0"].depth, views["cam0"].instance)
    with pytest.raises(ValueError, match="camera 'cam0' rgb"):
        write_scene(tmp_path / "s", SceneRecord(record.meta, views))
    assert not is_scene_complete(tmp_path / "s")
