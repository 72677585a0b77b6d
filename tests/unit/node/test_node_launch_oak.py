"""The OAK launch file (launch/robot_oak.yaml) parses into the launcher's oak_rig role. Serving
real OAK devices needs hardware that cannot be attached here; see tests/unit/calibration/test_oak.py."""

from pathlib import Path

import pytest

from slotlifter_node.cli.launch import LaunchConfig, LaunchFileError

ROOT = Path(__file__).resolve().parents[3]


def test_robot_oak_launch_file_parses_with_its_oak_section():
    config = LaunchConfig.load(ROOT / "launch" / "robot_oak.yaml")
    assert config.processes == ("oak_rig", "node", "grasp_client")
    assert [camera["camera"] for camera in config.oak["cameras"]] == ["left", "right", "top"]


def test_oak_rig_without_oak_section_is_refused(tmp_path):
    launch = tmp_path / "bad.yaml"
    launch.write_text("processes: [oak_rig, node]\n")
    with pytest.raises(LaunchFileError, match="oak_rig.*needs an 'oak' section"):
        LaunchConfig.load(launch)
