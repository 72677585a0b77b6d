"""Checkpoint round trip, the fp16 export and the clear errors."""

import dataclasses

import pytest
import torch

from slotlifter_node.model.presets import load_preset
from slotlifter_node.model.slotlifter import SlotLifter
from slotlifter_node.training.checkpoint import (
    CheckpointError,
    attach_appearance,
    average_weights,
    capture_rng_state,
    export_half,
    load_checkpoint,
    load_weights_into,
    reconfigure,
    restore_rng_state,
    save_checkpoint,
)
from slotlifter_node.training.optim import build_optimizer
from tiny_model import TINY_MODEL

TINY = {"model": TINY_MODEL}


@pytest.fixture
def preset():
    return load_preset("tabletop-small", TINY)


def test_round_trip_keeps_weights_config_optimiser_and_step(tmp_path, preset):
    torch.manual_seed(0)
    model = SlotLifter(preset.model)
    optimizer = build_optimizer(model.parameters(), 1e-3, 0.0)
    sum(p.sum() for p in model.parameters()).backward()
    optimizer.step()
    path = save_checkpoint(tmp_path / "c.pt", model, preset, step=17, optimizer=optimizer, rng=capture_rng_state())
    loaded, loaded_preset, state = load_checkpoint(path, expected=preset)
    assert loaded_preset == preset and state.step == 17
    for name, tensor in model.state_dict().items():
        assert torch.equal(tensor, loaded.state_dict()[name]), name
    fresh = build_optimizer(loaded.parameters(), 1e-3, 0.0)
    fresh.load_state_dict(state.optimizer)
    assert torch.equal(fresh.state_dict()["state"][0]["exp_avg"], optimizer.state_dict()["state"][0]["exp_avg"])


def test_rng_states_round_trip():
    import random

    import numpy as np

    state = capture_rng_state()
    first = (random.random(), np.random.rand(), torch.rand(1).item())
    restore_rng_state(state)
    assert (random.random(), np.random.rand(), torch.rand(1).item()) == first


def test_half_export_is_smaller_and_loads_as_float32(tmp_path, preset):
    model = SlotLifter(preset.model)
    full = save_checkpoint(tmp_path / "full.pt", model, preset, step=3, optimizer=build_optimizer(model.parameters(), 1e-3, 0.0))
    half = export_half(full, tmp_path / "half.pt")
    stored = torch.load(half, weights_only=True)["model"]
    assert all(t.dtype == torch.float16 for t in stored.values() if t.is_floating_point())
    assert half.stat().st_size < full.stat().st_size
    loaded, _, state = load_checkpoint(half)
    assert state.step == 3 and state.optimizer is None
    assert all(p.dtype == torch.float32 for p in loaded.parameters())
    for name, tensor in model.state_dict().items():
        if tensor.is_floating_point():
            assert torch.allclose(loaded.state_dict()[name], tensor, rtol=1e-3, atol=1e-4), name


def test_corrupt_or_truncated_file_fails_clearly(tmp_path, preset):
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="garbage.pt: not a readable checkpoint"):
        load_checkpoint(garbage)
    good = save_checkpoint(tmp_path / "good.pt", SlotLifter(preset.model), preset, step=0)
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(CheckpointError, match="truncated.pt: not a readable checkpoint"):
        load_checkpoint(truncated)
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "absent.pt")


def test_other_version_or_foreign_file_fails_clearly(tmp_path, preset):
    path = save_checkpoint(tmp_path / "c.pt", SlotLifter(preset.model), preset, step=0)
    content = torch.load(path, weights_only=True)
    torch.save({**content, "version": 99}, tmp_path / "v99.pt")
    with pytest.raises(CheckpointError, match="format version 99, this code reads version 1"):
        load_checkpoint(tmp_path / "v99.pt")
    torch.save({"weights": torch.zeros(1)}, tmp_path / "foreign.pt")
    with pytest.raises(CheckpointError, match="not a SlotLifter checkpoint"):
        load_checkpoint(tmp_path / "foreign.pt")


def test_config_not_matching_the_requested_preset_fails_naming_the_field(tmp_path, preset):
    path = save_checkpoint(tmp_path / "c.pt", SlotLifter(preset.model), preset, step=0)
    other = load_preset("tabletop-small", {**TINY, "model": {**TINY["model"], "slot_attention": {"num_slots": 6, "slot_dim": 16}}})
    with pytest.raises(CheckpointError, match=r"model\.slot_attention\.num_slots: checkpoint 4, requested 6"):
        load_checkpoint(path, expected=other)
    # schedule differences are not a model mismatch
    load_checkpoint(path, expected=dataclasses.replace(preset, train=dataclasses.replace(preset.train, lr=1.0)))


def test_weights_go_into_a_grown_model_but_not_into_another_one(tmp_path, preset):
    torch.manual_seed(0)
    path = save_checkpoint(tmp_path / "c.pt", SlotLifter(preset.model), preset, step=0)
    grown = SlotLifter(dataclasses.replace(preset.model, encoder=dataclasses.replace(preset.model.encoder, input_skip=True)))
    assert load_weights_into(grown, path) == ["encoder.input_skip.bias", "encoder.input_skip.weight"]
    torch.testing.assert_close(grown.empty_slot, torch.load(path, weights_only=True)["model"]["empty_slot"])
    wider = load_preset("tabletop-small", {**TINY, "model": {**TINY["model"], "slot_attention": {"num_slots": 4, "slot_dim": 24}}})
    with pytest.raises(CheckpointError, match=r"empty_slot \(checkpoint \(1, 1, 16\), model \(1, 1, 24\)\)"):
        load_weights_into(SlotLifter(wider.model), path)


def test_weights_trained_for_one_density_activation_go_into_no_model_of_the_other(tmp_path, preset):
    path = save_checkpoint(tmp_path / "c.pt", SlotLifter(preset.model), preset, step=0)
    softplus = dataclasses.replace(preset.model, decoder=dataclasses.replace(preset.model.decoder, density_activation="softplus"))
    with pytest.raises(CheckpointError, match=r"trained with decoder\.density_activation 'relu', not 'softplus'"):
        load_weights_into(SlotLifter(softplus), path)
    with pytest.raises(CheckpointError, match=r"density_activation 'relu', not 'softplus'"):
        reconfigure(path, tmp_path / "d.pt", {"model": {"decoder": {"density_activation": "softplus"}}})
    assert load_weights_into(SlotLifter(preset.model), path) == []


def test_averaged_weights_are_the_mean_and_other_models_are_refused(tmp_path, preset):
    torch.manual_seed(0)
    first, second = SlotLifter(preset.model), SlotLifter(preset.model)
    a = save_checkpoint(tmp_path / "a.pt", first, preset, step=5)
    b = save_checkpoint(tmp_path / "b.pt", second, preset, step=9, optimizer=build_optimizer(second.parameters(), 1e-3, 0.0))
    averaged, _, state = load_checkpoint(average_weights([a, b], tmp_path / "mean.pt"), expected=preset)
    assert state.step == 9 and state.optimizer is None
    for name, tensor in averaged.state_dict().items():
        if tensor.is_floating_point():
            assert torch.allclose(tensor, (first.state_dict()[name] + second.state_dict()[name]) / 2), name

    wider = load_preset("tabletop-small", {**TINY, "model": {**TINY["model"], "slot_attention": {"num_slots": 6, "slot_dim": 16}}})
    other = save_checkpoint(tmp_path / "other.pt", SlotLifter(wider.model), wider, step=1)
    with pytest.raises(CheckpointError, match="num_slots|slot_dim"):
        average_weights([other, b], tmp_path / "bad.pt")


def test_reconfigure_sets_options_without_parameters_and_refuses_the_others(tmp_path, preset):
    torch.manual_seed(0)
    path = save_checkpoint(tmp_path / "c.pt", SlotLifter(preset.model), preset, step=7)
    copy = reconfigure(path, tmp_path / "backdrop.pt", {"model": {"decoder": {"backdrop_grid": 8}}}, half=True)
    _, loaded_preset, state = load_checkpoint(copy)
    assert loaded_preset.model.decoder.backdrop_grid == 8 and state.step == 7 and state.optimizer is None
    assert all(t.dtype == torch.float16 for t in torch.load(copy, weights_only=True)["model"].values() if t.is_floating_point())
    with pytest.raises(CheckpointError, match="need training"):
        reconfigure(path, tmp_path / "bad.pt", {"model": {"decoder": {"colour_blending": True}}})
    with pytest.raises(CheckpointError, match="unknown key"):
        reconfigure(path, tmp_path / "bad.pt", {"model": {"decoder": {"no_such_option": 1}}})


def test_attach_appearance_keeps_one_partition_and_the_others_decoder(tmp_path, preset):
    torch.manual_seed(0)
    base = SlotLifter(preset.model)
    tuned = SlotLifter(preset.model)
    tuned.load_state_dict(base.state_dict())
    with torch.no_grad():
        tuned.decoder.log_density_scale.add_(1.0)  # a fine-tune of the decoder alone
    partition = save_checkpoint(tmp_path / "partition.pt", tuned, preset, step=11)
    appearance = save_checkpoint(tmp_path / "appearance.pt", base, preset, step=3)
    model, combined, state = load_checkpoint(attach_appearance(partition, appearance, tmp_path / "both.pt", half=True))
    assert combined.model.decoder.separate_appearance and state.step == 11 and state.optimizer is None
    for name, tensor in tuned.state_dict().items():
        assert torch.equal(model.state_dict()[name], tensor.half().float()), name
    for name, tensor in base.decoder.state_dict().items():
        assert torch.equal(model.appearance_decoder.state_dict()[name], tensor.half().float()), name

    with torch.no_grad():
        next(tuned.encoder.parameters()).add_(1.0)
    elsewhere = save_checkpoint(tmp_path / "elsewhere.pt", tuned, preset, step=12)
    with pytest.raises(CheckpointError, match="encoder.*differs"):
        attach_appearance(elsewhere, appearance, tmp_path / "bad.pt")
