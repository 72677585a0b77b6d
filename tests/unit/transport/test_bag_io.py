"""Bags through rosbags: split result bags that survive a kill, and clear errors on bad input bags."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from slotlifter_node import messages
from slotlifter_node.frames import ObjectResult, SceneObjects
from slotlifter_node.transport.bag import BagError, BagReader, ResultBagWriter, SegmentPolicy


def _scene(sequence: int) -> SceneObjects:
    points = np.array([[0.1, 0.0, 0.02], [0.11, 0.01, 0.03], [0.12, 0.0, 0.05]], np.float32) + sequence * 0.01
    obj = ObjectResult(
        track_id=3, slot=2, points=points, colors=np.full((3, 3), 200, np.uint8), point_confidence=np.full(3, 0.9, np.float32),
        masks={"cam0": np.eye(4, dtype=bool)}, centroid=points.mean(0), box_center=points.mean(0), box_extent=np.array([0.02, 0.01, 0.03]),
        box_rotation=np.eye(3), confidence=0.8, visible_cameras=("cam0",),
    )
    labels = {"cam0": np.eye(4, dtype=np.uint16) * 3}
    return SceneObjects((obj,), None, labels, stamp_ns=1_000_000_000 + sequence * 100_000_000, sequence=sequence, frame_id="world")


def _write(writer: ResultBagWriter, sequences) -> None:
    for sequence in sequences:
        scene = _scene(sequence)
        writer.write("/slotlifter/objects", scene.stamp_ns, messages.slot_object_array(scene))
        writer.end_frame_set()


def _sequences(path: Path) -> list[int]:
    with BagReader(path, messages.typestore()) as bag:
        return [int(m.message.sequence) for m in bag.messages(["/slotlifter/objects"])]


def _new_writer(path: Path, resume: bool = False, storage: str = "mcap") -> ResultBagWriter:
    writer = ResultBagWriter(path, messages.typestore(), storage=storage, policy=SegmentPolicy(max_frame_sets=2, max_seconds=1e9), resume=resume)
    writer.add_topic("/slotlifter/objects", messages.SLOT_OBJECT_ARRAY)
    return writer


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_split_bag_reads_back_whole(tmp_path, storage):
    writer = _new_writer(tmp_path / "out", storage=storage)
    _write(writer, range(5))
    writer.close()
    assert _sequences(tmp_path / "out") == [0, 1, 2, 3, 4]
    suffix = ".mcap" if storage == "mcap" else ".db3"
    assert sorted(p.name for p in (tmp_path / "out").glob(f"*{suffix}")) == [f"out_{i}{suffix}" for i in range(3)]


def test_segments_decode_independently_with_the_mcap_package(tmp_path):
    """No slotlifter code on the reading side: the embedded schema alone decodes our custom type."""
    writer = _new_writer(tmp_path / "out")
    _write(writer, range(3))
    writer.close()
    decoded = []
    for segment in sorted((tmp_path / "out").glob("*.mcap")):
        with segment.open("rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for schema, channel, _, message in reader.iter_decoded_messages():
                assert schema.name == messages.SLOT_OBJECT_ARRAY and schema.encoding == "ros2msg"
                decoded.append((message.sequence, message.objects[0].track_id, message.objects[0].cloud.width))
    assert decoded == [(0, 3, 3), (1, 3, 3), (2, 3, 3)]


def test_a_killed_writer_leaves_a_valid_bag_and_resume_continues(tmp_path):
    writer = _new_writer(tmp_path / "out")
    _write(writer, range(5))  # segments [0, 1], [2, 3] closed; [4] still open
    del writer  # what SIGKILL does: no close(), the open segment stays half-written
    assert _sequences(tmp_path / "out") == [0, 1, 2, 3]
    resumed = _new_writer(tmp_path / "out", resume=True)
    _write(resumed, range(4, 7))
    resumed.close()
    assert _sequences(tmp_path / "out") == [0, 1, 2, 3, 4, 5, 6]
    assert not (tmp_path / "out" / ".partial").exists()


def test_existing_output_is_not_overwritten(tmp_path):
    _new_writer(tmp_path / "out").close()
    with pytest.raises(BagError, match="exists already.*--resume"):
        _new_writer(tmp_path / "out")


def test_truncated_bag_gives_a_clear_error(tmp_path):
    writer = _new_writer(tmp_path / "out")
    _write(writer, range(2))
    writer.close()
    segment = tmp_path / "out" / "out_0.mcap"
    segment.write_bytes(segment.read_bytes()[: segment.stat().st_size // 2])
    with pytest.raises(BagError, match=r"out.*truncated, corrupt or not a bag"):
        BagReader(tmp_path / "out", messages.typestore())
    with pytest.raises(BagError, match="truncated, corrupt"):
        BagReader(segment, messages.typestore())


def test_unknown_topics_and_non_bags_are_named(tmp_path):
    writer = _new_writer(tmp_path / "out")
    _write(writer, range(1))
    writer.close()
    with BagReader(tmp_path / "out", messages.typestore()) as bag:
        with pytest.raises(BagError, match=r"no topic \['/cam9/image_raw'\]"):
            list(bag.messages(["/cam9/image_raw"]))
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(BagError, match="not a bag file"):
        BagReader(tmp_path / "notes.txt", messages.typestore())
    with pytest.raises(BagError, match="no such bag"):
        BagReader(tmp_path / "missing.mcap", messages.typestore())
