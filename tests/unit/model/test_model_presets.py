"""Presets, overrides and the checkpoint round trip; parameter counts; model/ stays pure."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

import slotlifter_node.model
from slotlifter_node.model.presets import PRESETS, PresetError, load_model_config, load_preset, preset_from_dict, preset_to_dict
from slotlifter_node.model.slotlifter import SlotLifter

PAPER_PRESETS = ("clevr567", "room-chair", "room-diverse", "room-texture", "kitchen-shiny", "kitchen-matte", "scannet", "dtu")


def test_every_dataset_has_a_preset_and_builds():
    assert set(PAPER_PRESETS) | {"tabletop-small"} == set(PRESETS)
    for name, preset in PRESETS.items():
        assert preset.name == name
        SlotLifter(preset.model)


def test_paper_numbers_per_dataset():
    slots = {"clevr567": 8, "scannet": 8, "dtu": 8, "room-chair": 5, "room-diverse": 5, "room-texture": 5, "kitchen-shiny": 5, "kitchen-matte": 5}
    for name, num_slots in slots.items():
        preset = PRESETS[name]
        real = name in ("scannet", "dtu")
        assert preset.model.num_slots == num_slots
        assert preset.model.feature_dim == (32 if real else 64)
        assert preset.data.num_source_views == (4 if real else 1)
        assert preset.train.scene_batch == (2 if real else 4)
        assert (preset.model.num_points, preset.model.num_fine_points) == ((64, 64) if real else (96, 0))
        assert preset.train.ray_batch == 1024 and preset.train.lr == 5e-5 and preset.train.max_steps == 250_000
    assert PRESETS["scannet"].data.image_size == (480, 640) and PRESETS["dtu"].data.image_size == (300, 400)
    assert PRESETS["tabletop-small"].data.num_source_views == 4


def test_clevr567_has_the_reference_parameter_count():
    parameters = sum(p.numel() for p in SlotLifter(PRESETS["clevr567"].model).parameters())
    assert abs(parameters - 10.39e6) / 10.39e6 < 0.01, parameters


def test_overrides_apply_nested_values():
    preset = load_preset("clevr567", {"train": {"lr": 1e-4, "max_steps": 10}, "model": {"slot_attention": {"num_slots": 6}}})
    assert preset.train.lr == 1e-4 and preset.train.max_steps == 10 and preset.model.num_slots == 6
    assert PRESETS["clevr567"].model.num_slots == 8  # the preset itself is untouched
    assert load_model_config("room-chair", {"sampling": {"num_points": 12}}).num_points == 12
    # YAML 1.1 reads 5e-5 as a string; a float field accepts what float() parses
    assert load_preset("dtu", yaml.safe_load("train: {lr: 5e-5}")).train.lr == 5e-5
    assert load_preset("dtu", {"data": {"image_size": [240, 320]}}).data.image_size == (240, 320)


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"train": {"learning_rate": 1.0}}, r"train\.learning_rate: unknown key"),
        ({"model": {"decoder": {"heads": 2}}}, r"model\.decoder\.heads: unknown key"),
        ({"model": {"slot_attention": {"num_slots": "eight"}}}, r"model\.slot_attention\.num_slots: expected int"),
        ({"model": {"slot_attention": {"num_slots": 2.5}}}, r"model\.slot_attention\.num_slots: expected int"),
        ({"train": {"lr": "fast"}}, r"train\.lr: expected float"),
        ({"model": {"lifting": {"view_aggregation": "max"}}}, r"model\.lifting\.view_aggregation: must be one of"),
        ({"data": {"image_size": [64]}}, r"data\.image_size: expected a list of 2"),
        ({"train": {"lr": -1.0}}, r"train: TrainConfig\.lr must be positive"),
        ({"model": {"decoder": {"drop_path": 1.5}}}, r"model\.decoder: DecoderConfig\.drop_path must be in"),
        ({"model": {"encoder": 3}}, r"model\.encoder: expected a mapping"),
        ({"data": {"num_source_views": 4}}, r"view_aggregation 'single' needs data\.num_source_views 1"),
        ({"train": {"optimizer": "sgd"}}, r"train\.optimizer: must be one of \('lion', 'adamw'\)"),
        ({"train": {"slot_guidance_weight": -1.0}}, r"TrainConfig\.slot_guidance_weight must be >= 0"),
        ({"train": {"object_ray_fraction": 0.6, "boundary_ray_fraction": 0.5}}, r"object_ray_fraction 0\.6 \+ boundary_ray_fraction 0\.5 \+ per_object_ray_fraction 0\.0 exceeds 1"),
        ({"train": {"object_ray_fraction": 0.6, "per_object_ray_fraction": 0.5}}, r"per_object_ray_fraction 0\.5 exceeds 1"),
        ({"data": {"target_size": [0, 64]}}, r"DataConfig\.target_size must be None or two positive ints"),
    ],
)
def test_bad_overrides_fail_naming_the_key(overrides, message):
    with pytest.raises(PresetError, match=message):
        load_preset("clevr567", overrides)


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(PresetError, match="unknown preset 'clevr'.*clevr567"):
        load_preset("clevr")


def test_dict_round_trip_through_yaml():
    for preset in PRESETS.values():
        text = yaml.safe_dump(preset_to_dict(preset))
        assert preset_from_dict(yaml.safe_load(text)) == preset
    with pytest.raises(PresetError, match=r"train\.nonsense: unknown key"):
        preset_from_dict({"name": "x", "train": {"nonsense": 1}})


# model/ computes on tensors only: no file or network I/O, logging, ROS, simulator or UI.
_ALLOWED_IMPORTS = {"__future__", "dataclasses", "math", "typing", "types", "torch", "slotlifter_node"}
_ALLOWED_PROJECT_MODULES = ("slotlifter_node.model", "slotlifter_node.types", "slotlifter_node.config", "slotlifter_node.geometry.rays")
_FORBIDDEN_CALLS = {"open", "print", "input", "breakpoint"}


def test_model_package_imports_nothing_from_io_ros_or_sim():
    for path in sorted(Path(slotlifter_node.model.__file__).parent.glob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                assert node.level == 0, f"{path.name}: use absolute imports"
                names = [node.module]
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                assert node.func.id not in _FORBIDDEN_CALLS, f"{path.name}:{node.lineno} calls {node.func.id}()"
                continue
            else:
                continue
            for name in names:
                assert name.split(".")[0] in _ALLOWED_IMPORTS, f"{path.name}:{node.lineno} imports {name}"
                if name.startswith("slotlifter_node"):
                    assert name.startswith(_ALLOWED_PROJECT_MODULES), f"{path.name}:{node.lineno} imports {name}"
