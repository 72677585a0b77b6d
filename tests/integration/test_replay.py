"""Offline replay end to end: `sim record` bags -> replay -> result bags read back two ways.

Real parts throughout: the live simulated rig records the bags, the node's synchroniser and
the perception pipeline run on them, with a tiny randomly initialised model (replay's
correctness does not depend on what the model finds, only on every frame set being accounted
for). Nothing is mocked.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from slotlifter_node import messages, ros_codecs
from slotlifter_node.geometry.rig import load_rig
from slotlifter_node.node.params import NodeParams
from slotlifter_node.perception.pipeline import Perception, PerceptionConfig
from slotlifter_node.replay import (
    DropReason, ReplayError, ReplayOptions, inspect_bag, load_topic_config, read_status_records, replay,
)
from slotlifter_node.transport.bag import BagError, BagReader, ResultBagWriter, SegmentPolicy
from slotlifter_sim.live import LiveRigConfig
from slotlifter_sim.record import GROUND_TRUTH_TOPIC, RecordConfig, record

REPO = Path(__file__).resolve().parents[2]
RIG_FILE = REPO / "calibration" / "rigs" / "sim-tabletop-4cam.yaml"
FRAME_SETS = 4
WIDTH = 32
RENDER = 8
# a pipeline preset small enough for a few frame sets a second on a shared CPU
TINY = {"model": {"encoder": {"feature_dim": 8, "stem_width": 8, "stage_widths": [8, 8, 8], "stage_blocks": [1, 1, 1]},
                  "slot_attention": {"num_slots": 3, "slot_dim": 16}, "lifting": {"point_dim": 16},
                  "decoder": {"colour_hidden": 8}, "sampling": {"num_points": 4}},
        "data": {"image_size": [32, 32], "target_size": None}}


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("replay")


@pytest.fixture(scope="module")
def checkpoint(workdir) -> Path:
    from slotlifter_node.model.presets import load_preset
    from slotlifter_node.model.slotlifter import SlotLifter
    from slotlifter_node.training.checkpoint import save_checkpoint

    torch.manual_seed(0)
    preset = load_preset("tabletop-small", TINY)
    return save_checkpoint(workdir / "tiny.pt", SlotLifter(preset.model), preset, step=0)


def _record(workdir: Path, name: str, bag_format: str = "mcap", frame_sets: int = FRAME_SETS, **overrides) -> Path:
    live = LiveRigConfig(rate_hz=10.0, width=WIDTH, with_depth=False, realtime=False, seed=3)
    return record(load_rig(RIG_FILE), RecordConfig(workdir / name, bag_format, frame_sets, live=live, **overrides), progress=False)


@pytest.fixture(scope="module")
def mcap_bag(workdir) -> Path:
    return _record(workdir, "input_mcap")


def _perception(checkpoint: Path) -> Perception:
    from slotlifter_node.training.checkpoint import load_checkpoint

    model, preset, _ = load_checkpoint(checkpoint)
    return Perception(model, preset, PerceptionConfig(render_size=(RENDER, RENDER)), load_rig(RIG_FILE))


def _options(bag: Path, out: Path, **overrides) -> ReplayOptions:
    topics = inspect_bag(bag).proposal
    return ReplayOptions(bag=bag, topics=topics, rig=load_rig(RIG_FILE), out=out, progress=False, **overrides)


def _objects_sequences_with_mcap(out: Path) -> list[int]:
    """The SlotObjectArray sequences, decoded by the mcap package from the embedded schemas alone."""
    sequences = []
    for segment in sorted(out.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1])):
        with segment.open("rb") as stream:
            for _, channel, _, message in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=["/slotlifter/objects"]):
                sequences.append(int(message.sequence))
    return sequences


def test_inspect_lists_topics_and_proposes_a_working_config(mcap_bag):
    inspection = inspect_bag(mcap_bag)
    counts = {topic.name: topic.count for topic in inspection.topics}
    assert counts["/cam0/image_raw"] == FRAME_SETS and counts[GROUND_TRUTH_TOPIC] == FRAME_SETS and counts["/tf_static"] == 1
    assert next(t for t in inspection.topics if t.name == "/cam1/image_raw").rate_hz == pytest.approx(10.0, rel=0.1)
    assert inspection.proposal.extrinsics == "tf_static"
    assert [(c.name, c.image_topic, c.camera_info_topic) for c in inspection.proposal.cameras] == [
        (f"cam{i}", f"/cam{i}/image_raw", f"/cam{i}/camera_info") for i in range(4)]
    assert "proposed topic config" in inspection.format()


@pytest.fixture(scope="module")
def round_trip(mcap_bag, checkpoint, workdir):
    """The mcap bag replayed with every output on: (result bag, PLY/PNG folder, summary)."""
    out, files = workdir / "out_round_trip", workdir / "files_round_trip"
    return out, files, replay(_options(mcap_bag, out, passthrough=True, ply_dir=files, panel_dir=files), _perception(checkpoint))


def test_round_trip_read_back_with_rosbags_and_mcap(mcap_bag, round_trip):
    out, files, summary = round_trip
    assert (summary.found, summary.processed) == (FRAME_SETS, FRAME_SETS)
    assert len(list(files.glob("*.png"))) == FRAME_SETS and len(list(files.glob("*.ply"))) == sum(summary.objects_per_frame_set)
    records = read_status_records(out)
    assert [r.sequence for r in records] == list(range(FRAME_SETS)) and all(r.dropped is None for r in records)
    assert [r.num_objects for r in records] == list(summary.objects_per_frame_set)
    with BagReader(out, messages.typestore()) as bag:
        counts = bag.message_counts()
        assert counts["/slotlifter/objects"] == counts["/slotlifter/cloud"] == counts["/slotlifter/labels/cam2"] == FRAME_SETS
        assert counts["/cam0/image_raw"] == FRAME_SETS and counts["/tf_static"] == 1
        truth_stamps = []
        for message in bag.messages(["/slotlifter/objects", "/slotlifter/cloud"]):
            if message.topic == "/slotlifter/cloud":
                cloud = messages.decode_point_cloud(message.message)
                assert cloud.points.shape[1] == 3 and np.isfinite(cloud.points).all()
            else:
                scene = messages.decode_slot_object_array(message.message)
                assert sorted(scene.labels) == ["cam0", "cam1", "cam2", "cam3"] and scene.labels["cam0"].shape == (WIDTH, WIDTH)
                truth_stamps.append(scene.stamp_ns)
    with BagReader(mcap_bag, messages.typestore()) as bag:
        recorded = [messages.stamp_ns(m.message.header) for m in bag.messages([GROUND_TRUTH_TOPIC])]
    # results carry their frame set's stamp: the mean of the cameras' jittered stamps
    assert np.abs(np.array(truth_stamps) - np.array(recorded)).max() < 3_000_000
    assert _objects_sequences_with_mcap(out) == list(range(FRAME_SETS))


@pytest.mark.parametrize("bag_format", ["ros1", "sqlite3"])
def test_ros1_and_sqlite3_inputs_give_the_same_frame_sets(bag_format, round_trip, checkpoint, workdir):
    bag = _record(workdir, "input.bag" if bag_format == "ros1" else "input_db3", bag_format)
    out = workdir / f"out_{bag_format}"
    summary = replay(_options(bag, out, storage="sqlite3" if bag_format == "sqlite3" else "mcap", passthrough=True), _perception(checkpoint))
    assert summary.processed == FRAME_SETS
    with BagReader(out, messages.typestore()) as result:  # ROS 1 inputs pass through as ROS 2 CDR
        camera_info = next(iter(result.messages(["/cam3/camera_info"]))).message
        assert result.message_counts()["/cam3/image_raw"] == FRAME_SETS and camera_info.width == WIDTH
    def relative(records):  # each recording starts at its own wall-clock time; the jitter is seeded
        return [(r.sequence, r.stamp_ns - records[0].stamp_ns, r.cameras) for r in records]

    assert relative(read_status_records(out)) == relative(read_status_records(round_trip[0]))


def test_compressed_images_rig_extrinsics_and_recorded_rate(checkpoint, workdir):
    bag = _record(workdir, "input_jpeg", frame_sets=2, compressed=True)  # 0.1 s of recorded time
    options = _options(bag, workdir / "out_jpeg", rate=0.04)  # 25 x slower than recorded: 2.5 s
    options = replace(options, topics=replace(options.topics, extrinsics="rig"))
    assert options.topics.cameras[0].image_topic == "/cam0/image_raw/compressed"
    summary = replay(options, _perception(checkpoint))
    assert summary.processed == 2
    assert summary.total_s >= 2.4 and summary.waiting_s > 0.5


def _edited_copy(source: Path, target: Path, edit) -> Path:
    """A copy of a recorded bag with `edit(topic, message, frame_index)` applied; it returns
    the message to write or None to leave it out (a camera that missed a trigger)."""
    writer = ResultBagWriter(target, messages.typestore(), policy=SegmentPolicy(max_frame_sets=2**30, max_seconds=float("inf")))
    seen: dict[str, int] = {}
    with BagReader(source, messages.typestore()) as bag:
        for topic, msgtype in bag.topic_types().items():
            writer.add_topic(topic, msgtype)
        for message in bag.messages(list(bag.topic_types())):
            index = seen[message.topic] = seen.get(message.topic, -1) + 1
            edited = edit(message.topic, message.message, index)
            if edited is not None:
                writer.write(message.topic, message.log_time_ns, edited)
    writer.end_frame_set()
    writer.close()
    return target


def test_bad_input_is_counted_and_explained_never_skipped(mcap_bag, checkpoint, workdir):
    def edit(topic, message, index):
        if topic == "/cam2/image_raw" and index == 0:
            return None  # missed trigger -> incomplete sync
        if topic == "/cam1/image_raw" and index == 1:
            message.data = message.data[: len(message.data) // 2]  # torn image -> decode error
        if topic == "/cam0/camera_info" and index == 2:
            message.width, message.height = 640, 480  # calibration of another resolution
        return message

    bag = _edited_copy(mcap_bag, workdir / "input_bad", edit)
    out = workdir / "out_bad"
    summary = replay(_options(bag, out, params=NodeParams(min_cameras=4)), _perception(checkpoint))
    assert summary.found == FRAME_SETS
    assert (summary.processed, summary.dropped(DropReason.INCOMPLETE_SYNC), summary.dropped(DropReason.DECODE_ERROR),
            summary.dropped(DropReason.BAD_CALIBRATION)) == (1, 1, 1, 1)
    details = {r.dropped: r.detail for r in summary.records if r.dropped}
    assert "cam2" in details[DropReason.INCOMPLETE_SYNC]
    assert "camera 'cam1'" in details[DropReason.DECODE_ERROR] and "rgb8 image 32x32" in details[DropReason.DECODE_ERROR]
    assert "camera 'cam0'" in details[DropReason.BAD_CALIBRATION] and "32x32 but its calibration is 640x480" in details[DropReason.BAD_CALIBRATION]
    assert {r.dropped: r.detail for r in read_status_records(out) if r.dropped} == details
    assert "dropped, decode error: 1" in summary.format()


class _KeepingFrameSets:
    """The real pipeline, keeping each frame set it is given (to look at what replay decoded)."""

    def __init__(self, perception: Perception) -> None:
        self.perception, self.frame_sets = perception, []

    def process(self, frame_set):
        self.frame_sets.append(frame_set)
        return self.perception.process(frame_set)


@pytest.fixture(scope="module")
def depth_bag(workdir) -> Path:
    live = LiveRigConfig(rate_hz=10.0, width=WIDTH, with_depth=True, realtime=False, seed=3)
    return record(load_rig(RIG_FILE), RecordConfig(workdir / "input_depth", "mcap", 3, live=live), progress=False)


def test_depth_topics_reach_the_pipeline_with_their_images(depth_bag, checkpoint, workdir):
    options = _options(depth_bag, workdir / "out_depth", passthrough=True)
    assert [c.depth_topic for c in options.topics.cameras] == [f"/cam{i}/depth/image_rect" for i in range(4)]
    assert "depth: /cam1/depth/image_rect" in options.topics.to_yaml()
    pipeline = _KeepingFrameSets(_perception(checkpoint))
    summary = replay(options, pipeline)
    assert summary.processed == 3 and summary.images_without_depth == 0
    with BagReader(depth_bag, messages.typestore()) as bag:
        recorded = {(m.topic, messages.stamp_ns(m.message.header)): ros_codecs.image_to_depth(m.message, m.topic)
                    for m in bag.messages([f"/cam{i}/depth/image_rect" for i in range(4)])}
    for frame_set in pipeline.frame_sets:
        for name, frame in frame_set.frames.items():
            np.testing.assert_array_equal(frame.depth, recorded[(f"/{name}/depth/image_rect", frame.stamp_ns)])
    with BagReader(workdir / "out_depth", messages.typestore()) as result:
        assert result.message_counts()["/cam2/depth/image_rect"] == 3


def test_a_depth_image_that_does_not_decode_leaves_its_frame_rgb_only(depth_bag, checkpoint, workdir):
    def edit(topic, message, index):
        if topic == "/cam1/depth/image_rect" and index == 1:
            message.encoding = "mono8"
        return message

    bag = _edited_copy(depth_bag, workdir / "input_bad_depth", edit)
    pipeline = _KeepingFrameSets(_perception(checkpoint))
    summary = replay(_options(bag, workdir / "out_bad_depth"), pipeline)
    assert summary.processed == 3 and summary.images_without_depth == 1
    assert pipeline.frame_sets[1].frames["cam1"].depth is None and pipeline.frame_sets[1].frames["cam0"].depth is not None
    assert "images without depth" in summary.format()


def test_missing_or_mistyped_topics_stop_before_replay(mcap_bag, checkpoint, workdir, tmp_path):
    config = tmp_path / "topics.yaml"
    config.write_text("extrinsics: tf_static\ncameras:\n  cam0: {image: /cam0/image_raw, camera_info: /cam0/info}\n")
    with pytest.raises(ReplayError, match="topic /cam0/info is not in the bag"):
        replay(replace(_options(mcap_bag, tmp_path / "o1"), topics=load_topic_config(config)), _perception(checkpoint))
    config.write_text(f"cameras:\n  cam0: {{image: {GROUND_TRUTH_TOPIC}}}\n")
    with pytest.raises(ReplayError, match="has message type slotlifter_msgs/msg/SlotObjectArray, expected sensor_msgs/msg/Image"):
        replay(replace(_options(mcap_bag, tmp_path / "o2"), topics=load_topic_config(config)), _perception(checkpoint))
    config.write_text("cameras:\n  cam0: {image: /cam0/image_raw, camera: oops}\n")
    with pytest.raises(ReplayError, match=r"camera 'cam0': unknown key\(s\) \['camera'\]"):
        load_topic_config(config)


def test_bag_cut_off_mid_file_is_a_clear_error(mcap_bag, workdir, tmp_path):
    cut = tmp_path / "cut.mcap"
    whole = (mcap_bag / f"{mcap_bag.name}_0.mcap").read_bytes()
    cut.write_bytes(whole[: len(whole) * 2 // 3])
    with pytest.raises(BagError, match=r"cut.mcap: cannot open the bag .*truncated, corrupt or not a bag"):
        inspect_bag(cut)


def _replay_process(bag: Path, out: Path, checkpoint: Path, *extra: str) -> subprocess.Popen:
    """`slotlifter replay` in its own process (the argument parser of the real subcommand)."""
    code = ("import argparse, sys; from slotlifter_node.cli import replay; p = argparse.ArgumentParser(); "
            "replay.add_parser(p.add_subparsers()); a = p.parse_args(sys.argv[1:]); sys.exit(a.func(a))")
    topics = out.parent / f"{out.name}_topics.yaml"
    topics.write_text(inspect_bag(bag).proposal.to_yaml())
    command = [sys.executable, "-c", code, "replay", str(bag), "--topics", str(topics), "--rig", str(RIG_FILE),
               "--checkpoint", str(checkpoint), "--out", str(out), "--render-size", str(RENDER), "--no-progress", *extra]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})


def _wait_for_first_segment(process: subprocess.Popen, out: Path, timeout_s: float = 120) -> None:
    deadline = time.monotonic() + timeout_s
    while not (out / "metadata.yaml").exists():
        assert process.poll() is None, process.stdout.read()
        assert time.monotonic() < deadline, "no segment closed in time"
        time.sleep(0.1)


@pytest.mark.slow
@pytest.mark.parametrize("kill_signal", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_killed_half_way_leaves_a_valid_bag_and_resume_finishes_it(kill_signal, checkpoint, workdir):
    bag = _record(workdir, f"input_long_{kill_signal.name}", frame_sets=10)
    out = workdir / f"out_killed_{kill_signal.name}"
    process = _replay_process(bag, out, checkpoint, "--segment-seconds", "0")  # a segment per frame set
    _wait_for_first_segment(process, out)
    process.send_signal(kill_signal)
    output = process.communicate(timeout=60)[0]
    partial = read_status_records(out)  # the bag is valid: it opens and its records decode
    assert 1 <= len(partial) < 10, output
    with BagReader(out, messages.typestore()) as result:
        assert result.message_counts()["/slotlifter/objects"] == sum(r.dropped is None for r in partial)
    if kill_signal != signal.SIGKILL:  # a graceful stop: the frame set in progress is finished
        assert process.returncode == 128 + kill_signal, output
        assert "INTERRUPTED" in output and f"processed: {len(partial)}" in output
    resumed = _replay_process(bag, out, checkpoint, "--resume")
    output = resumed.communicate(timeout=300)[0]
    assert resumed.returncode == 0, output
    assert f"({len(partial)} already in the output)" in output
    final = read_status_records(out)
    assert sorted(r.sequence for r in final) == list(range(10))  # every frame set exactly once
    with BagReader(out, messages.typestore()) as result:
        assert result.message_counts()["/slotlifter/objects"] == 10
    assert "frame sets found: 10 (" in output
