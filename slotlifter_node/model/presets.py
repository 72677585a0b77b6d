"""Named presets (the paper's settings per dataset, plus our CPU preset) and YAML-style overrides.

`load_preset("clevr567", {"train": {"lr": 1e-4}, "model": {"slot_attention": {"num_slots": 6}}})`
returns a new frozen `Preset`; an unknown key or a value of the wrong type or range fails with
a `PresetError` naming the dotted key. `preset_to_dict` / `preset_from_dict` turn a preset into
plain YAML-safe dicts and back, for run directories and checkpoints.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Literal

from slotlifter_node.config import DataConfig, Preset, TrainConfig
from slotlifter_node.model.config import (
    EncoderConfig,
    LiftingConfig,
    ModelConfig,
    SamplingConfig,
    SlotAttentionConfig,
)


class PresetError(ValueError):
    """A preset name, override key or value that cannot be used; the message names it."""


# uORF-format synthetic data (CLEVR-567, Room-*, Kitchen-*): uORF's depth range 6..20 divided by
# its scene scale 7, so the scene fits about [-1, 1]^3 and the background box 0.64 applies.
_UORF_DATA = DataConfig(image_size=(128, 128), num_source_views=1, near=6.0 / 7.0, far=20.0 / 7.0)
_PAPER_TRAIN = TrainConfig()


def _uorf_preset(name: str, num_slots: int) -> Preset:
    model = ModelConfig(slot_attention=SlotAttentionConfig(num_slots=num_slots))
    return Preset(name, model, _UORF_DATA, _PAPER_TRAIN)


def _real_preset(name: str, image_size: tuple[int, int], near: float, far: float) -> Preset:
    """ScanNet / DTU: 4 source views, D_f 32, 64 coarse + 64 fine points, 2 scenes a batch."""
    model = ModelConfig(
        encoder=EncoderConfig(feature_dim=32),
        slot_attention=SlotAttentionConfig(num_slots=8),
        lifting=LiftingConfig(view_aggregation="mean_var"),
        sampling=SamplingConfig(num_points=64, num_fine_points=64),
    )
    data = DataConfig(image_size=image_size, num_source_views=4, near=near, far=far)
    return Preset(name, model, data, dataclasses.replace(_PAPER_TRAIN, scene_batch=2))


# Our CPU preset, for 2-7 tabletop objects + table seen by 4 cameras, on 2 CPU cores.
# Scenes are normalised by the rig's SceneBox (workspace half extent ~0.35 m -> 1 model unit), so
# cameras 0.5-1.0 m from the table centre sit ~1.4-3 model units away: near 0.5 / far 5.0 cover
# the whole workspace from every camera. The background box 1.0 is the workspace itself.
# Widths chosen by measurement: at 64x64 the decoder's points (scenes x rays x P) dominate the
# step, not the encoder; D 64 with 2 x 256 x 48 points took 0.60 s a step, over the 0.5 s budget.
# Measured: one training step (encode, render, MSE, backward, Lion) at 64x64 source images took a
# median 0.316 s on the 2 CPU cores (`python benchmarks/bench_model.py`, load 1.8; table in
# benchmarks/results/bench_model.md); with today's recipe (128x128 sources, AdamW, slot
# guidance) the real training loop, data loading included, runs at about 2.7 steps/s there.
_TABLETOP_SMALL = Preset(
    "tabletop-small",
    ModelConfig(
        encoder=EncoderConfig(feature_dim=32, stem_width=32, stage_widths=(32, 64, 128), stage_blocks=(2, 2, 2)),
        slot_attention=SlotAttentionConfig(num_slots=8, slot_dim=128),
        lifting=LiftingConfig(view_aggregation="mean_var"),
        sampling=SamplingConfig(num_points=32),
    ),
    # Source images go to the encoder at 128x128 (the 64x64 data upsampled) while targets stay at
    # 64x64: the finer 32x32 token grid lets slot attention separate objects a few pixels wide
    # (a perfect 16x16 token partition scores FG-ARI 0.77 on the val views, 32x32 0.94).
    DataConfig(image_size=(128, 128), target_size=(64, 64), num_source_views=4, near=0.5, far=5.0),
    # The paper's 250k-step schedule never leaves warm-up on a CPU. Compressed to a run of hours,
    # and changed where measurement said so (models/slotlifter-tabletop.md): AdamW instead of
    # Lion, the locality box on for the whole run with a floor 1 cm above the table top (the sim
    # rig's workspace box: centre z 0.115 m, half extent 0.3 m, table at z 0), so the background
    # slot owns the table from the first step; lifted features for every ray after 500 steps;
    # depth supervision from the sim; and slot guidance (`training.slot_guidance`), without
    # which no run here ever left the one-slot phase.
    dataclasses.replace(
        _PAPER_TRAIN, scene_batch=2, ray_batch=128, max_steps=7_000, optimizer="adamw", lr=5e-4, warmup_steps=300,
        lr_half_life=6_000, slot_noise_steps=3_000, lift_anneal_steps=500, locality_steps=12_000,
        background_box=1.0, background_floor=(0.01 - 0.115) / 0.3, depth_loss_weight=0.1,
        slot_guidance_weight=1.0, slot_guidance_position_weight=3.0, slot_guidance_render_weight=0.3,
        val_every=500, val_scenes=3, checkpoint_every=250,
    ),
)

PRESETS: dict[str, Preset] = {
    preset.name: preset
    for preset in (
        _uorf_preset("clevr567", 8),
        _uorf_preset("room-chair", 5),
        _uorf_preset("room-diverse", 5),
        _uorf_preset("room-texture", 5),
        _uorf_preset("kitchen-shiny", 5),
        _uorf_preset("kitchen-matte", 5),
        # ScanNet scenes are metric indoor rooms, depth 0.1-8 m in model units after normalisation.
        _real_preset("scannet", (480, 640), near=0.1, far=8.0),
        # DTU: the usual 425-905 mm depth range with scenes scaled by 1/200.
        _real_preset("dtu", (300, 400), near=2.125, far=4.525),
        _TABLETOP_SMALL,
    )
}


def load_preset(name: str, overrides: dict | None = None) -> Preset:
    """The named preset with nested overrides applied, e.g. {"train": {"lr": 1e-4}}."""
    if name not in PRESETS:
        raise PresetError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}")
    return with_overrides(PRESETS[name], overrides or {})


def with_overrides(preset: Preset, overrides: dict) -> Preset:
    """`preset` with nested overrides applied, checked as `load_preset` checks them."""
    return _apply(preset, overrides, prefix="")


def load_model_config(preset: str, overrides: dict | None = None) -> ModelConfig:
    """The model part of a preset; `overrides` address ModelConfig fields, e.g. {"slot_attention": {"num_slots": 6}}."""
    return load_preset(preset, {"model": overrides or {}}).model


def preset_to_dict(preset: Preset) -> dict:
    """Plain nested dict of lists, numbers and strings (YAML-safe)."""
    return _plain(dataclasses.asdict(preset))


def preset_from_dict(values: dict) -> Preset:
    """Inverse of `preset_to_dict`. Fields missing from `values` (configs saved by an older
    version) take today's defaults; unknown ones fail."""
    if not isinstance(values, dict) or "name" not in values:
        raise PresetError("preset dict needs a 'name' and the 'model', 'data', 'train' sections")
    default = Preset(str(values["name"]), ModelConfig(), DataConfig(), TrainConfig())
    rest = {key: value for key, value in values.items() if key != "name"}
    return _apply(default, rest, prefix="")


def _apply(config: Any, overrides: dict, prefix: str) -> Any:
    if not isinstance(overrides, dict):
        raise PresetError(f"{prefix.rstrip('.') or 'overrides'}: expected a mapping, got {type(overrides).__name__}")
    fields = {f.name: f for f in dataclasses.fields(config)}
    hints = typing.get_type_hints(type(config))
    changes = {}
    for key, value in overrides.items():
        dotted = prefix + str(key)
        if key not in fields:
            raise PresetError(f"{dotted}: unknown key; {type(config).__name__} has {', '.join(fields)}")
        current = getattr(config, key)
        if dataclasses.is_dataclass(current):
            changes[key] = _apply(current, value, dotted + ".")
        else:
            changes[key] = _coerce(value, hints[key], dotted)
    try:
        return dataclasses.replace(config, **changes)
    except ValueError as error:
        raise PresetError(f"{prefix.rstrip('.') or 'preset'}: {error}") from None


def _coerce(value: Any, annotation: Any, dotted: str) -> Any:
    """`value` checked against (and minimally converted to) the field's annotated type."""
    origin = typing.get_origin(annotation)
    if origin is Literal:
        if value not in typing.get_args(annotation):
            raise PresetError(f"{dotted}: must be one of {typing.get_args(annotation)}, got {value!r}")
        return value
    if origin is tuple:
        item_types = typing.get_args(annotation)
        if isinstance(value, (list, tuple)) and len(item_types) == 2 and item_types[1] is Ellipsis:
            item_types = (item_types[0],) * len(value)  # tuple[T, ...]: any length
        if not isinstance(value, (list, tuple)) or len(value) != len(item_types):
            raise PresetError(f"{dotted}: expected a list of {len(item_types)} values, got {value!r}")
        return tuple(_coerce(item, item_type, f"{dotted}[{i}]") for i, (item, item_type) in enumerate(zip(value, item_types)))
    if origin in (typing.Union, types.UnionType):
        for option in typing.get_args(annotation):
            try:
                return _coerce(value, option, dotted)
            except PresetError:
                continue
        raise PresetError(f"{dotted}: {value!r} matches none of {annotation}")
    if annotation is type(None):
        if value is not None:
            raise PresetError(f"{dotted}: expected null, got {value!r}")
        return value
    if annotation is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if annotation is float and isinstance(value, str):
        # PyYAML reads "5e-5" (no dot) as a string; accept exactly what float() parses.
        try:
            return float(value)
        except ValueError:
            raise PresetError(f"{dotted}: expected float, got str {value!r}") from None
    if annotation in (int, float, str, bool) and (type(value) is not annotation):
        raise PresetError(f"{dotted}: expected {annotation.__name__}, got {type(value).__name__} {value!r}")
    return value


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value
