"""Checkpoints: the model's weights with the resolved config that built them, plus (for
training) optimiser, step and random-number states so that `--resume` continues exactly.

A checkpoint is one `torch.save` file holding a plain dict:
    format: "slotlifter-checkpoint"    version: CHECKPOINT_VERSION
    config: `preset_to_dict(preset)`   model: state dict (float32, or float16 when exported)
    step: optimiser steps done         optimizer / rng: None in exported (shipping) files
It is read with `weights_only=True`, so loading a checkpoint never runs pickled code.
"""

from __future__ import annotations

import os
import random
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from slotlifter_node.config import Preset
from slotlifter_node.model.config import ModelConfig
from slotlifter_node.model.presets import (
    PresetError,
    preset_from_dict,
    preset_to_dict,
    with_overrides,
)
from slotlifter_node.model.slotlifter import SlotLifter

CHECKPOINT_FORMAT = "slotlifter-checkpoint"
CHECKPOINT_VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used: unreadable, of another version, or for another config."""


@dataclass(frozen=True, eq=False)
class TrainingState:
    """What a checkpoint holds besides the model: step, optimiser and RNG states (None when
    the file is an export without them)."""

    step: int
    optimizer: dict | None
    rng: dict | None


def capture_rng_state() -> dict:
    """The python, numpy and torch (CPU and every CUDA device) generator states."""
    numpy_state = np.random.get_state()
    return {
        "python": random.getstate(),
        "numpy": (numpy_state[0], torch.from_numpy(numpy_state[1].astype(np.int64)), *numpy_state[2:]),
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
    }


def restore_rng_state(state: dict) -> None:
    random.setstate(_as_tuples(state["python"]))
    kind, key, *rest = state["numpy"]
    np.random.set_state((kind, key.numpy().astype(np.uint32), *rest))
    torch.set_rng_state(state["torch"])
    if state["cuda"] and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def _as_tuples(value):
    # python's random state is nested tuples; a round trip may turn them into lists
    return tuple(_as_tuples(item) for item in value) if isinstance(value, (list, tuple)) else value


def save_checkpoint(
    path: str | Path,
    model: torch.nn.Module,
    preset: Preset,
    *,
    step: int,
    optimizer: torch.optim.Optimizer | None = None,
    rng: dict | None = None,
    half: bool = False,
) -> Path:
    """Write a checkpoint atomically (a crash mid-write never leaves a truncated file behind).

    half: store the weights as float16 (the shipping export; loading casts them back).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    weights = {name: (tensor.half() if half and tensor.is_floating_point() else tensor).detach().cpu() for name, tensor in model.state_dict().items()}
    content = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "config": preset_to_dict(preset),
        "model": weights,
        "step": int(step),
        "optimizer": optimizer.state_dict() if optimizer is not None else None,
        "rng": rng,
    }
    temporary = path.with_name(path.name + ".tmp")
    torch.save(content, temporary)
    os.replace(temporary, path)
    return path


def load_checkpoint(
    path: str | Path, map_location: str | torch.device = "cpu", *, expected: Preset | None = None
) -> tuple[SlotLifter, Preset, TrainingState]:
    """The model (float32, on `map_location`), the preset it was trained with, and its state.

    expected: the preset the caller means to use; a checkpoint whose model config differs
    fails naming the differing fields (the weights would not fit, or mean something else).
    """
    path = Path(path)
    content = _read(path, map_location)
    try:
        preset = preset_from_dict(content["config"])
    except PresetError as error:
        raise CheckpointError(f"{path}: its config is not valid for this version of the code: {error}") from None
    if expected is not None:
        _check_same_model(path, preset, expected)
    model = SlotLifter(preset.model)
    try:
        model.load_state_dict(content["model"])
    except RuntimeError as error:
        raise CheckpointError(f"{path}: weights do not fit the model its config describes: {error}") from None
    model.to(map_location)
    return model, preset, TrainingState(step=int(content["step"]), optimizer=content["optimizer"], rng=content["rng"])


def load_weights_into(model: SlotLifter, path: str | Path) -> list[str]:
    """Warm start: copy a checkpoint's weights into a model whose architecture may have grown
    (e.g. a new encoder branch). Returns the names of the parameters it had no weights for,
    which keep their initial values. A weight of another shape, or one the model has no place
    for, fails naming it: that is another architecture, not a grown one; so does a checkpoint
    whose density activation differs (the same shapes, but its logits were trained for the other)."""
    path = Path(path)
    content = _read(path, "cpu")
    _check_density_activation(path, content["config"].get("model", {}).get("decoder", {}).get("density_activation", "relu"), model.config)
    weights = content["model"]
    own = model.state_dict()
    unknown = sorted(set(weights) - set(own))
    misshaped = sorted(name for name in set(weights) & set(own) if weights[name].shape != own[name].shape)
    if unknown or misshaped:
        listed = [f"{name} (no such parameter)" for name in unknown] + [
            f"{name} (checkpoint {tuple(weights[name].shape)}, model {tuple(own[name].shape)})" for name in misshaped
        ]
        raise CheckpointError(f"{path}: weights do not fit this model: {'; '.join(listed[:8])}")
    model.load_state_dict({name: value.to(own[name].dtype) for name, value in weights.items()}, strict=False)
    return sorted(set(own) - set(weights))


def _check_density_activation(path: Path, trained_for: str, config: ModelConfig) -> None:
    if trained_for != config.decoder.density_activation:
        raise CheckpointError(
            f"{path}: its weights were trained with decoder.density_activation {trained_for!r}, not "
            f"{config.decoder.density_activation!r}: the same weights would render another density; set {trained_for!r}"
        )


def export_half(source: str | Path, destination: str | Path) -> Path:
    """A float16, optimiser-free copy of a checkpoint for shipping (about a quarter the size)."""
    model, preset, state = load_checkpoint(source)
    return save_checkpoint(destination, model, preset, step=state.step, half=True)


def reconfigure(source: str | Path, destination: str | Path, overrides: dict, *, half: bool = False) -> Path:
    """An optimiser-free copy of a checkpoint whose config has `overrides` applied (nested, as
    `slotlifter train --config`), for options that add no parameters (e.g. `decoder.backdrop_grid`):
    the same weights must fit the new model exactly. half: store float16, as `export_half`."""
    model, preset, state = load_checkpoint(source)
    try:
        changed = with_overrides(preset, overrides)
    except PresetError as error:
        raise CheckpointError(f"{source}: {error}") from None
    _check_density_activation(Path(source), preset.model.decoder.density_activation, changed.model)
    twin = SlotLifter(changed.model)
    try:
        twin.load_state_dict(model.state_dict())
    except RuntimeError as error:
        raise CheckpointError(f"{source}: these options change the model's parameters, so they need training (slotlifter train --init-from): {error}") from None
    return save_checkpoint(destination, twin, changed, step=state.step, half=half)


def average_weights(sources: list[str | Path], destination: str | Path) -> Path:
    """One optimiser-free checkpoint whose float weights are the mean of those of `sources`
    (checkpoints of one model, e.g. one fine-tune's steps: weight averaging); its step is the last
    source's. Checkpoints of differing model configs fail naming the fields."""
    if not sources:
        raise CheckpointError("average_weights: no checkpoints given")
    model, preset, state = load_checkpoint(sources[-1])
    weights = [load_checkpoint(source, expected=preset)[0].state_dict() for source in sources[:-1]] + [model.state_dict()]
    model.load_state_dict({
        name: sum(w[name] for w in weights) / len(weights) if value.is_floating_point() else value
        for name, value in weights[-1].items()
    })
    return save_checkpoint(destination, model, preset, step=state.step)


def attach_appearance(partition: str | Path, appearance: str | Path, destination: str | Path, *, half: bool = False) -> Path:
    """One optimiser-free checkpoint with `decoder.separate_appearance`: `partition`'s weights
    and config, and `appearance`'s decoder as the appearance decoder. Both must be one model with
    the same weights outside their decoders (e.g. a fine-tune of the decoder's partition path from
    `appearance`): the appearance decoder has to read the slots and features it was trained on.
    Its step is the partition's. half: store float16, as `export_half`."""
    (model, preset, state), (look, look_preset, _) = load_checkpoint(partition), load_checkpoint(appearance)
    _check_same_model(Path(appearance), look_preset, preset)
    weights = model.state_dict()
    for name, tensor in look.state_dict().items():
        if not name.startswith("decoder.") and not torch.equal(tensor, weights[name]):
            raise CheckpointError(f"{appearance}: {name} differs from {partition}'s; the appearance decoder would read slots or features it was not trained on")
    combined = with_overrides(preset, {"model": {"decoder": {"separate_appearance": True}}})
    twin = SlotLifter(combined.model)
    twin.load_state_dict(weights | {f"appearance_decoder.{name}": tensor for name, tensor in look.decoder.state_dict().items()})
    return save_checkpoint(destination, twin, combined, step=state.step, half=half)


def _read(path: Path, map_location) -> dict:
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        content = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as error:  # torch raises several unrelated types for a damaged file
        raise CheckpointError(f"{path}: not a readable checkpoint (corrupt or truncated?): {type(error).__name__}: {error}") from None
    if not isinstance(content, dict) or content.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path}: not a SlotLifter checkpoint (no '{CHECKPOINT_FORMAT}' header)")
    if content.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(
            f"{path}: checkpoint format version {content.get('version')!r}, this code reads version {CHECKPOINT_VERSION}"
        )
    missing = [key for key in ("config", "model", "step", "optimizer", "rng") if key not in content]
    if missing:
        raise CheckpointError(f"{path}: checkpoint lacks {missing}")
    return content


def _check_same_model(path: Path, found: Preset, expected: Preset) -> None:
    differences = _differences(preset_to_dict(found)["model"], preset_to_dict(expected)["model"], "model")
    if differences:
        listed = "; ".join(f"{key}: checkpoint {a!r}, requested {b!r}" for key, a, b in differences)
        raise CheckpointError(f"{path}: trained with preset {found.name!r}, whose model differs from the requested {expected.name!r}: {listed}")


def _differences(found, expected, prefix: str) -> list[tuple[str, object, object]]:
    if isinstance(found, dict) and isinstance(expected, dict):
        keys = list(dict.fromkeys([*found, *expected]))
        return [d for key in keys for d in _differences(found.get(key), expected.get(key), f"{prefix}.{key}")]
    return [] if found == expected else [(prefix, found, expected)]
