"""The wire contract: .msg files vs their Python mirrors, and every converter's round trip."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from rosbags.typesys import get_types_from_msg

from slotlifter_node import messages
from slotlifter_node.frames import ObjectResult, SceneObjects
from slotlifter_node.node.core import NodeDiagnostics

MIRRORS = {messages.SLOT_OBJECT: ObjectResult, messages.SLOT_OBJECT_ARRAY: SceneObjects}


def make_object(track_id: int, count: int, rng: np.random.Generator, rotation: np.ndarray | None = None) -> ObjectResult:
    points = rng.normal(0.0, 0.05, size=(count, 3)).astype(np.float32)
    return ObjectResult(
        track_id=track_id, slot=track_id + 2, points=points, colors=rng.integers(0, 256, (count, 3)).astype(np.uint8),
        point_confidence=rng.random(count).astype(np.float32), masks={},
        centroid=points.mean(axis=0).astype(np.float64), box_center=np.array([0.1, -0.2, 0.05]),
        box_extent=np.array([0.04, 0.06, 0.1]), box_rotation=np.eye(3) if rotation is None else rotation,
        confidence=0.75, visible_cameras=("cam0", "cam2"),
    )


@pytest.fixture
def scene() -> SceneObjects:
    rng = np.random.default_rng(3)
    angle = 0.4
    rotation = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    labels = {"cam0": np.zeros((6, 7), np.uint16), "cam2": np.zeros((6, 7), np.uint16)}
    labels["cam0"][1:3, 2:4] = 4
    labels["cam2"][4:, :2] = 9
    return SceneObjects(objects=(make_object(4, 30, rng, rotation), make_object(9, 11, rng)), background=None, labels=labels,
                        stamp_ns=1_700_000_123_456_789_012, sequence=41, frame_id="rig_world", missing_cameras=("cam1",))


@pytest.mark.parametrize("typename", sorted(MIRRORS))
def test_msg_files_match_their_python_mirrors(typename):
    text = messages.custom_definitions()[typename]
    _, fields = get_types_from_msg(text, typename)[typename]
    msg_fields = [name for name, _ in fields]
    assert sorted(msg_fields) == sorted(messages.MIRROR_FIELDS[typename]), f"{typename}: .msg fields and MIRROR_FIELDS differ"
    mirrored = {name for names in messages.MIRROR_FIELDS[typename].values() for name in names}
    dataclass_fields = {spec.name for spec in dataclasses.fields(MIRRORS[typename])}
    assert mirrored | set(messages.NOT_ON_WIRE[typename]) == dataclass_fields
    assert not mirrored & set(messages.NOT_ON_WIRE[typename])


def test_slot_object_array_round_trips_through_cdr(scene):
    data = messages.serialize(messages.slot_object_array(scene))
    decoded = messages.decode_slot_object_array(messages.deserialize(data, messages.SLOT_OBJECT_ARRAY))
    assert (decoded.stamp_ns, decoded.sequence, decoded.frame_id, decoded.missing_cameras) == (scene.stamp_ns, 41, "rig_world", ("cam1",))
    for got, want in zip(decoded.objects, scene.objects, strict=True):
        assert (got.track_id, got.slot, got.visible_cameras) == (want.track_id, want.slot, want.visible_cameras)
        np.testing.assert_array_equal(got.points, want.points)
        np.testing.assert_array_equal(got.colors, want.colors)
        np.testing.assert_array_equal(got.point_confidence, want.point_confidence)
        np.testing.assert_allclose(got.box_rotation, want.box_rotation, atol=1e-12)
        np.testing.assert_allclose(got.box_extent, want.box_extent)
        assert got.confidence == pytest.approx(want.confidence)
        np.testing.assert_array_equal(got.masks["cam0"], scene.labels["cam0"] == want.track_id)
    for name, labels in scene.labels.items():
        np.testing.assert_array_equal(decoded.labels[name], labels)


def test_a_left_handed_box_frame_is_published_as_the_same_box():
    rng = np.random.default_rng(0)
    mirrored = np.diag([1.0, 1.0, -1.0])
    obj = make_object(1, 5, rng, rotation=mirrored)
    scene = SceneObjects((obj,), None, {}, 0, 0, "world")
    decoded = messages.decode_slot_object_array(messages.deserialize(messages.serialize(messages.slot_object_array(scene)), messages.SLOT_OBJECT_ARRAY))
    rotation = decoded.objects[0].box_rotation
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    np.testing.assert_allclose(np.abs(rotation), np.abs(mirrored), atol=1e-12)  # same axes, one flipped


def test_point_cloud_layout_and_bytes_decode_back_to_the_same_points(scene):
    cloud = messages.deserialize(messages.serialize(messages.point_cloud(scene.objects, scene.stamp_ns, scene.frame_id)), messages.POINT_CLOUD2)
    count = sum(len(obj.points) for obj in scene.objects)
    assert (cloud.height, cloud.width, cloud.point_step, cloud.row_step, cloud.is_dense) == (1, count, 24, 24 * count, True)
    assert [(f.name, f.offset, f.datatype, f.count) for f in cloud.fields] == [
        ("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1), ("rgb", 12, 7, 1), ("object_id", 16, 6, 1), ("confidence", 20, 7, 1)]
    # read the bytes with a plain numpy layout, independently of decode_point_cloud
    raw = np.frombuffer(np.asarray(cloud.data).tobytes(), dtype=np.dtype([("xyz", "<f4", 3), ("rgb", "<u4"), ("id", "<u4"), ("conf", "<f4")]))
    np.testing.assert_array_equal(raw["xyz"], np.concatenate([obj.points for obj in scene.objects]))
    np.testing.assert_array_equal(raw["id"], np.repeat([4, 9], [30, 11]))
    colors = np.concatenate([obj.colors for obj in scene.objects]).astype(np.uint32)
    np.testing.assert_array_equal(raw["rgb"], (colors[:, 0] << 16) | (colors[:, 1] << 8) | colors[:, 2])
    decoded = messages.decode_point_cloud(cloud)
    np.testing.assert_array_equal(decoded.of_object(9).points, scene.objects[1].points)
    np.testing.assert_array_equal(decoded.colors, np.concatenate([obj.colors for obj in scene.objects]))
    assert (decoded.stamp_ns, decoded.frame_id) == (scene.stamp_ns, "rig_world")


def test_a_cloud_with_a_nan_point_is_not_dense(scene):
    broken = dataclasses.replace(scene.objects[0], points=np.vstack([scene.objects[0].points[:-1], [[np.nan, 0, 0]]]).astype(np.float32))
    assert not messages.point_cloud((broken,), 0, "world").is_dense


def test_label_images_in_both_encodings_and_a_too_large_id_is_refused():
    labels = np.array([[0, 3], [255, 7]], dtype=np.uint16)
    for encoding in ("16UC1", "mono8"):
        image = messages.deserialize(messages.serialize(messages.label_image(labels, 5, "cam3", encoding)), messages.IMAGE)
        assert (image.encoding, image.header.frame_id, image.step) == (encoding, "cam3", 2 * (2 if encoding == "16UC1" else 1))
        np.testing.assert_array_equal(messages.decode_label_image(image), labels)
    with pytest.raises(ValueError, match="cam3.*300.*mono8"):
        messages.label_image(np.array([[300]], dtype=np.uint16), 5, "cam3", "mono8")


def test_detections_and_markers_carry_track_ids_and_the_header(scene):
    detections = messages.deserialize(messages.serialize(messages.detections(scene)), messages.DETECTION3D_ARRAY)
    assert [d.id for d in detections.detections] == ["4", "9"]
    assert messages.stamp_ns(detections.header) == scene.stamp_ns and detections.header.frame_id == "rig_world"
    assert detections.detections[1].bbox.size.z == pytest.approx(0.1)
    markers = messages.deserialize(messages.serialize(messages.markers(scene)), messages.MARKER_ARRAY).markers
    assert markers[0].action == 3  # DELETEALL first, so boxes of vanished objects disappear
    assert [(m.id, m.type, m.header.frame_id) for m in markers[1:]] == [(4, 1, "rig_world"), (9, 1, "rig_world")]


@pytest.mark.parametrize(("dropped", "failed", "missing", "level"), [(0, 0, (), 0), (3, 0, (), 1), (0, 0, ("cam1",), 1), (0, 2, (), 2)])
def test_diagnostics_levels(dropped, failed, missing, level):
    diagnostics = NodeDiagnostics(10, 7, dropped, failed, 1, 0, 30.0, 2.0, 0.4, 0.9, dropped, failed, missing, "boom" if failed else "")
    array = messages.deserialize(messages.serialize(messages.diagnostic_array(diagnostics, 123, "slotlifter_node")), messages.DIAGNOSTIC_ARRAY)
    status = array.status[0]
    assert status.level == level
    values = {kv.key: kv.value for kv in status.values}
    assert values["dropped"] == str(dropped) and values["missing_cameras"] == ",".join(missing)


def test_camera_info_round_trips_to_the_camera():
    from slotlifter_node import ros_codecs

    camera = distorted_camera()
    info = messages.deserialize(messages.serialize(messages.camera_info(camera, 9)), messages.CAMERA_INFO)
    back = ros_codecs.camera_info_to_camera(info, camera.name, camera.cam_to_world, "test")
    np.testing.assert_array_equal(back.K, camera.K)
    np.testing.assert_array_equal(back.dist, camera.dist)


def distorted_camera():
    from slotlifter_node.geometry.camera import Camera, look_at

    K = np.array([[50.0, 0, 32], [0, 51.0, 30], [0, 0, 1]])
    return Camera("cam0", 64, 60, K, look_at(np.array([0.5, 0, 0.5]), np.zeros(3)), np.array([0.1, -0.02, 0.001, 0.0, 0.003]))
