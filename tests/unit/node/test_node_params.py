"""Parameters: one dataclass, a params file that matches it, and bad values refused by name."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from slotlifter_node.node.params import NodeParams, ParamsError

REPO = Path(__file__).resolve().parents[3]


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "params.yaml"
    path.write_text(text)
    return path


def test_every_field_has_a_doc_and_a_valid_default():
    for spec in dataclasses.fields(NodeParams):
        assert spec.metadata["doc"], f"{spec.name} has no doc"
    NodeParams()  # the defaults pass their own checks


def test_the_shipped_params_file_is_the_dataclass_rendered():
    shipped = REPO / "launch" / "params" / "slotlifter.yaml"
    assert shipped.read_text() == NodeParams().to_ros_yaml(), "regenerate launch/params/slotlifter.yaml with NodeParams().to_ros_yaml()"
    assert NodeParams.from_yaml(shipped) == NodeParams()


def test_a_ros_params_file_overrides_fields(tmp_path):
    path = write(tmp_path, "/**:\n  ros__parameters:\n    sync_slop_s: 0.05\n    camera_names: [cam0, cam2]\n    inference_queue_length: 4\n")
    params = NodeParams.from_yaml(path)
    assert (params.sync_slop_s, params.camera_names, params.inference_queue_length) == (0.05, ("cam0", "cam2"), 4)


def test_a_node_named_section_is_read_too(tmp_path):
    path = write(tmp_path, "slotlifter_node:\n  ros__parameters:\n    sync_slop_s: 1\n")
    assert NodeParams.from_yaml(path).sync_slop_s == 1.0


@pytest.mark.parametrize(("body", "named"), [
    ("    sync_slop_s: 5.0\n", "'sync_slop_s'.*outside"),
    ("    inference_queue_length: 0\n", "'inference_queue_length'"),
    ("    image_qos_reliability: sometimes\n", "'image_qos_reliability'.*not one of"),
    ("    sync_queue_size: ten\n", "'sync_queue_size'.*expected int"),
    ("    camera_names: cam0\n", "'camera_names'.*list of strings"),
    ("    inference_queue_lenght: 3\n", r"unknown parameter\(s\) \['inference_queue_lenght'\]"),
])
def test_a_bad_params_file_is_refused_naming_the_parameter_and_file(tmp_path, body, named):
    path = write(tmp_path, "/**:\n  ros__parameters:\n" + body)
    with pytest.raises(ParamsError, match=named) as error:
        NodeParams.from_yaml(path)
    assert str(path) in str(error.value)


@pytest.mark.parametrize("text", ["just a string\n", "/**:\n  parameters: {}\n", "other_node:\n  ros__parameters: {}\n", "/**: [\n"])
def test_a_malformed_params_file_is_refused(tmp_path, text):
    with pytest.raises(ParamsError, match="params.yaml"):
        NodeParams.from_yaml(write(tmp_path, text))


def test_the_precision_choices_are_the_pipelines():
    from slotlifter_node.precision import PRECISIONS

    precision = next(spec for spec in dataclasses.fields(NodeParams) if spec.name == "precision")
    assert precision.metadata["choices"] == PRECISIONS

