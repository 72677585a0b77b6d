"""Launch files, package.xml, `slotlifter launch` and `slotlifter demo` (ROS-free)."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import signal
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: node_support
import node_support  # noqa: E402

from slotlifter_node.cli import demo, launch  # noqa: E402
from slotlifter_node.geometry.rig import load_rig  # noqa: E402
from slotlifter_node.node.params import NodeParams, ParamsError  # noqa: E402

REPO = node_support.REPO


def cli(module, *argv: str) -> int:
    parser = argparse.ArgumentParser()
    module.add_parser(parser.add_subparsers())
    args = parser.parse_args([module.__name__.rsplit(".", 1)[1], *argv])
    return args.func(args)


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    return node_support.write_tiny_checkpoint(tmp_path_factory.mktemp("ckpt") / "tiny.pt")


def test_package_xml_is_format_3_ament_python_with_the_runtime_dependencies():
    root = ElementTree.parse(REPO / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == "slotlifter_node"
    assert root.find("export").findtext("build_type") == "ament_python"
    depends = {element.text for element in root.findall("exec_depend")}
    assert {"rclpy", "sensor_msgs", "visualization_msgs", "diagnostic_msgs", "lifecycle_msgs"} <= depends
    for tag in ("version", "description", "maintainer", "license"):
        assert root.findtext(tag).strip(), tag


def test_the_ros2_launch_file_repeats_no_default():
    source = (REPO / "launch" / "slotlifter.launch.py").read_text()
    tree = ast.parse(source)
    literals = {node.value for node in ast.walk(tree) if isinstance(node, ast.Constant) and isinstance(node.value, (str, int, float))}
    defaults = {value for spec in dataclasses.fields(NodeParams) if (value := spec.default) not in ((), "", 0, 1, True, False)}
    assert not literals & defaults, f"the launch file re-types NodeParams defaults: {literals & defaults}"
    assert "generate_launch_description" in {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}


def test_the_sim_rig_launch_file_loads():
    config = launch.LaunchConfig.load(REPO / "launch" / "sim_rig.yaml")
    assert config.processes == ("sim_rig", "node", "grasp_client") and config.transport == "inprocess"
    assert config.node_params(checkpoint="x.pt").checkpoint == "x.pt"


def test_a_bad_launch_or_params_file_is_refused_by_name(tmp_path, capsys):
    bad_field = tmp_path / "bad.yaml"
    bad_field.write_text("transport: inprocess\nrig: {rate: 3}\n")
    assert cli(launch, str(bad_field)) == 2
    assert "field 'rig'" in capsys.readouterr().err
    bad_param = tmp_path / "bad_param.yaml"
    bad_param.write_text("parameters:\n  sync_slop_s: -1.0\n")
    assert cli(launch, str(bad_param)) == 2
    assert "'sync_slop_s'" in capsys.readouterr().err
    with pytest.raises(ParamsError, match="bogus"):
        launch.LaunchConfig(transport="inprocess", params_file=None, parameters={"bogus": 1}, rig=launch.RigSettings(),
                            zenoh_endpoint="", processes=()).node_params(None)


def test_launch_runs_rig_node_and_grasp_client_in_process(checkpoint, tmp_path, capfd):
    config = tmp_path / "rig.yaml"
    config.write_text((REPO / "launch" / "sim_rig.yaml").read_text().replace("params_file: params/slotlifter.yaml",
                                                                             f"params_file: {REPO / 'launch/params/slotlifter.yaml'}")
                      .replace("rate_hz: 2.0", "rate_hz: 4.0").replace("render_size: 32", "render_size: 16\n  inference_threads: 1"))
    assert cli(launch, str(config), "--checkpoint", str(checkpoint), "--frame-sets", "3") == 0
    out = capfd.readouterr().out
    assert out.count("[grasp client] stamp") >= 1 and "[node]" in out


def test_demo_fails_clearly_without_the_checkpoint(tmp_path, capsys):
    assert cli(demo, "--checkpoint", str(tmp_path / "missing.pt"), "--out", str(tmp_path)) == 2
    error = capsys.readouterr().err
    assert "missing.pt" in error and "checkpoint" in error


@pytest.mark.slow
def test_demo_writes_mcap_masks_and_clouds(checkpoint, tmp_path, capsys):
    assert cli(demo, "--checkpoint", str(checkpoint), "--frame-sets", "2", "--rate", "4", "--width", "64", "--out", str(tmp_path)) == 0
    out = capsys.readouterr().out
    assert "MCAP (open in Foxglove)" in out and "frame set" in out
    from mcap.reader import make_reader

    with open(tmp_path / "demo.mcap", "rb") as stream:
        topics = {channel.topic for channel in make_reader(stream).get_summary().channels.values()}
    assert {"/slotlifter/cloud", "/slotlifter/objects", "/slotlifter/markers", "/cam0/image_raw"} <= topics
    assert list((tmp_path / "masks").glob("frame_*.png"))
    for ply in (tmp_path / "clouds").glob("*.ply"):
        assert ply.read_text().startswith("ply\nformat ascii 1.0\n")


@pytest.mark.slow
def test_launch_over_zenoh_runs_one_process_per_role(checkpoint, tmp_path):
    port = node_support.free_port()
    config = tmp_path / "zenoh.yaml"
    config.write_text(f"transport: zenoh\nparameters: {{render_size: 16, inference_threads: 1}}\nrig: {{rate_hz: 4.0, width: 64, frame_sets: 3}}\n"
                      f"zenoh_endpoint: tcp/127.0.0.1:{port}\n")
    # started as from a script's `cmd &` or nohup: SIGINT arrives ignored, and the launcher must
    # still stop its children (each prints its summary only when it stops cleanly)
    completed = subprocess.run([sys.executable, "-m", "slotlifter_node.cli.launch", str(config), "--checkpoint", str(checkpoint)],
                               capture_output=True, text=True, timeout=300, cwd=REPO,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert completed.returncode == 0, completed.stderr
    assert "[grasp client] stamp" in completed.stdout and "[node]" in completed.stdout
    assert "did not stop" not in completed.stderr


def test_a_role_gives_up_on_a_transport_that_does_not_close():
    from slotlifter_node.transport.zenoh import ZenohTransport

    session = ZenohTransport("slotlifter_close_test", listen=(f"tcp/127.0.0.1:{node_support.free_port()}",))
    assert launch._closed_within(session, timeout_s=5.0)

    class WedgedTransport:
        """Stands in for a wedged Zenoh teardown, which no test can provoke on demand."""

        def close(self) -> None:
            threading.Event().wait()

    started = time.monotonic()
    assert not launch._closed_within(WedgedTransport(), timeout_s=0.2)
    assert time.monotonic() - started < 2.0


def test_the_node_parameters_configure_the_pipeline(checkpoint):
    from slotlifter_node.node.build import load_pipeline

    rig = load_rig(REPO / "calibration" / "rigs" / "sim-tabletop-4cam.yaml")
    perception = load_pipeline(NodeParams(checkpoint=str(checkpoint), render_size=32, precision="float32", use_measured_depth=False,
                                          fine_points=0, depth_segments=False, refine_masks=True), rig)
    assert perception.config.render_size == (32, 32) and perception.config.precision == "float32"
    assert not perception.config.use_measured_depth and not perception.config.depth_segments
    assert perception.config.mask_refinement is not None
    assert perception.config.surface_sampling.fine_points is None
    fast = load_pipeline(NodeParams(checkpoint=str(checkpoint), fine_points=4), rig)
    assert fast.config.surface_sampling.fine_points == 4 and fast.config.surface_sampling.background_skip == 0.5
    assert fast.config.depth_segments and fast.config.mask_refinement is None and fast.config.surface_masks is None
    assert load_pipeline(NodeParams(checkpoint=str(checkpoint), surface_masks=True), rig).config.surface_masks is not None
    assert str(perception.compute_dtype) == "torch.float32"
