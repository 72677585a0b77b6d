"""Self-training on pseudo-labels: the matched cross-entropy, the label files, the rays that carry
them, and the trainer using them (tiny generated data, a tiny untrained model)."""

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import torch
import yaml
from tiny_model import TINY_MODEL, generate_tiny_dataset

from slotlifter_node.cli.main import main as slotlifter_cli
from slotlifter_node.data.datasets import SceneRayDataset, make_collate, open_scenes
from slotlifter_node.data.format import DatasetFormatError
from slotlifter_node.data.pseudo_label_files import (
    NO_LABEL,
    read_scene_labels,
    write_scene_labels,
)
from slotlifter_node.model.presets import load_preset
from slotlifter_node.model.slotlifter import SlotLifter
from slotlifter_node.training.checkpoint import save_checkpoint
from slotlifter_node.training.pseudo_labels import make_pseudo_labels, object_balance_weights, pseudo_label_loss, token_pseudo_labels
from slotlifter_node.training.trainer import (
    _self_training,
    TrainOptions,
    latest_checkpoint,
    split_dataset,
    train,
)

TINY = {
    "model": TINY_MODEL,
    "data": {"image_size": [32, 32], "target_size": None},
    "train": {"ray_batch": 32, "warmup_steps": 2, "val_every": 100, "checkpoint_every": 100, "log_every": 5, "val_scenes": 1},
}


def test_loss_is_the_cross_entropy_of_the_labelled_rays():
    probs = torch.tensor([[[0.7, 0.2, 0.1], [0.1, 0.8, 0.1], [0.3, 0.3, 0.4]]])
    labels = torch.tensor([[0, 1, NO_LABEL]])
    assert pseudo_label_loss(probs, labels).item() == pytest.approx(-(math.log(0.7) + math.log(0.8)) / 2, rel=1e-5)


def test_background_rays_count_by_their_weight_and_the_matching_still_reads_them():
    # label 0 (the background) on ray 0, object label 5 on ray 1: the matching maps 5 to slot 1
    probs = torch.tensor([[[0.7, 0.2, 0.1], [0.1, 0.8, 0.1]]])
    labels = torch.tensor([[0, 5]])
    assert pseudo_label_loss(probs, labels, background_weight=0.0).item() == pytest.approx(-math.log(0.8), rel=1e-5)
    weighted = -(0.5 * math.log(0.7) + math.log(0.8)) / 1.5
    assert pseudo_label_loss(probs, labels, background_weight=0.5).item() == pytest.approx(weighted, rel=1e-5)
    assert pseudo_label_loss(probs, torch.tensor([[0, NO_LABEL]]), background_weight=0.0) is None


def test_object_balance_gives_each_object_of_a_scene_the_same_total_weight_at_exponent_one():
    # scene 0: one ray of object 3, nine of object 1, one background ray, one unlabelled ray
    labels = torch.tensor([[3] + [1] * 9 + [0, NO_LABEL], [0] * 12])
    weights = object_balance_weights(labels, 1.0)
    assert weights[0, 0].item() == pytest.approx(5.0) and weights[0, 1:10].sum().item() == pytest.approx(5.0)
    assert weights[0, :10].mean().item() == pytest.approx(1.0)  # object rays keep their mean weight
    assert weights[0, 10:].tolist() == [1.0, 1.0] and weights[1].eq(1.0).all()  # scene 1 has no object
    half = object_balance_weights(labels, 0.5)
    assert 1.0 < half[0, 0].item() < weights[0, 0].item()


def test_balanced_loss_weighs_the_small_object_up():
    # the small object's one ray is rendered in the large object's slot (merged), the large
    # object's nine rays well; the matching gives the small object another slot (0.1 either way)
    probs = torch.tensor([[[0.1, 0.8, 0.1]] + [[0.05, 0.9, 0.05]] * 9])
    labels = torch.tensor([[2] + [1] * 9])
    plain, balanced = pseudo_label_loss(probs, labels), pseudo_label_loss(probs, labels, object_balance=1.0)
    assert plain.item() == pytest.approx(-(math.log(0.1) + 9 * math.log(0.9)) / 10, rel=1e-5)
    assert balanced.item() == pytest.approx(-(math.log(0.1) + math.log(0.9)) / 2, rel=1e-5)


def test_loss_is_blind_to_which_ids_the_labels_use():
    torch.manual_seed(0)
    probs = torch.softmax(torch.randn(2, 50, 4), dim=-1)
    labels = probs.argmax(dim=-1)
    relabelled = torch.tensor([2, 3, 0, 1])[labels]  # the same partition under other ids
    assert pseudo_label_loss(probs, relabelled).item() == pytest.approx(pseudo_label_loss(probs, labels).item(), rel=1e-6)
    # the matching picks the slots that fit best: agreeing labels cost less than a shuffled partition
    shuffled = labels[:, torch.randperm(50)]
    assert pseudo_label_loss(probs, labels) < pseudo_label_loss(probs, shuffled)


def test_loss_is_none_without_labelled_rays_and_has_gradients_with_them():
    probs = torch.softmax(torch.randn(1, 4, 3), dim=-1).requires_grad_()
    assert pseudo_label_loss(probs, torch.full((1, 4), NO_LABEL)) is None
    pseudo_label_loss(probs, torch.tensor([[0, 0, 1, NO_LABEL]])).backward()
    assert probs.grad[0, :3].abs().sum() > 0 and probs.grad[0, 3].abs().sum() == 0


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return generate_tiny_dataset(tmp_path_factory.mktemp("data"))


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    torch.manual_seed(0)
    preset = load_preset("tabletop-small", TINY)
    path = tmp_path_factory.mktemp("model") / "tiny.pt"
    save_checkpoint(path, SlotLifter(preset.model), preset, step=0)
    return path


@pytest.fixture(scope="module")
def labels_dir(checkpoint, data_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("labels")
    assert make_pseudo_labels(checkpoint, data_dir, out) == 1  # one train scene
    return out


def test_labels_cover_each_source_view_at_the_target_size(labels_dir, data_dir, checkpoint):
    scenes = open_scenes(data_dir, "train")
    meta = scenes.meta(0)
    labels = read_scene_labels(labels_dir, meta.scene_id)
    assert sorted(labels) == sorted(camera.name for camera in meta.source_cameras)
    num_slots = TINY_MODEL["slot_attention"]["num_slots"]
    assert all(label.shape == (32, 32) and label.dtype == np.uint8 and label.max() < num_slots for label in labels.values())
    assert make_pseudo_labels(checkpoint, data_dir, labels_dir) == 0  # labelled cameras are skipped


def test_a_second_run_adds_the_novel_views(checkpoint, data_dir, tmp_path):
    assert make_pseudo_labels(checkpoint, data_dir, tmp_path) == 1
    meta = open_scenes(data_dir, "train").meta(0)
    source = read_scene_labels(tmp_path, meta.scene_id)
    assert make_pseudo_labels(checkpoint, data_dir, tmp_path, roles=("novel",)) == 1
    both = read_scene_labels(tmp_path, meta.scene_id)
    assert sorted(both) == sorted(camera.name for camera in meta.cameras)
    assert all(np.array_equal(both[name], label) for name, label in source.items())


def test_the_cli_labels_a_range_of_scenes(checkpoint, data_dir, tmp_path, capsys):
    args = ["pseudo-labels", "--checkpoint", str(checkpoint), "--data", str(data_dir), "--out", str(tmp_path), "--split", "test", "--stop", "1"]
    assert slotlifter_cli(args) == 0
    assert "labelled 1 scenes" in capsys.readouterr().out
    assert read_scene_labels(tmp_path, open_scenes(data_dir, "test").meta(0).scene_id)


def test_a_folder_of_other_labels_is_refused(labels_dir, data_dir, checkpoint):
    with pytest.raises(ValueError, match="holds pseudo-labels made with"):
        make_pseudo_labels(checkpoint, data_dir, labels_dir, split="val")


def test_rays_carry_the_label_of_their_pixel(labels_dir, data_dir):
    preset = load_preset("tabletop-small", TINY)
    dataset = SceneRayDataset(open_scenes(data_dir, "train"), preset.data, ray_batch=1, pseudo_labels=labels_dir)
    scene = dataset.full_scene(0)
    labels = read_scene_labels(labels_dir, scene.scene_id)
    for view in scene.views:
        carried = view.target.pseudo_label.reshape(view.height, view.width).numpy()
        if view.role == "source":
            np.testing.assert_array_equal(carried, labels[view.name])
        else:
            assert (carried == NO_LABEL).all()
    sample = dataset[0]
    assert sample.target.pseudo_label.shape == (1,)


def test_a_label_of_the_wrong_size_names_the_scene_and_camera(data_dir, tmp_path):
    scene_id = open_scenes(data_dir, "train").meta(0).scene_id
    write_scene_labels(tmp_path, scene_id, {"cam0": np.zeros((16, 16), np.uint8)})
    dataset = SceneRayDataset(open_scenes(data_dir, "train"), load_preset("tabletop-small", TINY).data, ray_batch=4, pseudo_labels=tmp_path)
    with pytest.raises(DatasetFormatError, match=f"scene {scene_id} camera cam0"):
        dataset[0]


def test_labelled_only_keeps_the_labelled_scenes(data_dir, tmp_path):
    preset = load_preset("tabletop-small", TINY)
    val_scene = open_scenes(data_dir, "val").meta(0).scene_id
    write_scene_labels(tmp_path, val_scene, {"cam0": np.zeros((32, 32), np.uint8)})
    kept = split_dataset(data_dir, "val", preset, tmp_path, labelled_only=True)
    assert len(kept) == 1 and kept.full_scene(0).scene_id == val_scene
    with pytest.raises(ValueError, match="labels none of the split"):
        split_dataset(data_dir, "train", preset, tmp_path, labelled_only=True)
    with pytest.raises(ValueError, match="needs a pseudo-label folder"):
        split_dataset(data_dir, "train", preset, None, labelled_only=True)


@pytest.mark.slow  # two 4-step tiny runs
def test_the_trainer_learns_from_the_labels(labels_dir, data_dir, tmp_path):
    def run(name, weight, pseudo_labels):
        config = tmp_path / f"{name}.yaml"
        config.write_text(yaml.safe_dump({**TINY, "train": {**TINY["train"], "pseudo_label_weight": weight}}))
        out = tmp_path / name
        train(TrainOptions(preset="tabletop-small", data=data_dir, out=out, config=config, steps=4, pseudo_labels=pseudo_labels))
        return torch.load(latest_checkpoint(out), weights_only=True)["model"]

    without, with_labels = run("without", 0.0, None), run("with", 1.0, labels_dir)
    assert any(not torch.equal(without[name], with_labels[name]) for name in without)
    with pytest.raises(ValueError, match="needs both a positive weight and a pseudo-label folder"):
        run("no-folder", 1.0, None)


def test_tokens_take_the_label_under_their_centre_in_attention_order():
    # one scene, two 4x4 views; 2x2 tokens per view: centres at pixels (1, 1), (1, 3), (3, 1), (3, 3)
    labels = torch.arange(32).reshape(1, 2, 4, 4)
    assert token_pseudo_labels(labels, (2, 2)).tolist() == [[5, 7, 13, 15, 21, 23, 29, 31]]


def test_source_views_carry_their_labels_and_padded_views_none(labels_dir, data_dir):
    preset = load_preset("tabletop-small", TINY)
    dataset = SceneRayDataset(open_scenes(data_dir, "train"), preset.data, ray_batch=4, pseudo_labels=labels_dir)
    sample = dataset[0]
    labels = read_scene_labels(labels_dir, sample.scene_id)
    names = sample.source.names
    assert sample.source_pseudo_label.shape == (len(names), 32, 32)
    for view, name in enumerate(names):
        np.testing.assert_array_equal(sample.source_pseudo_label[view].numpy(), labels[name])
    fewer = replace(sample, source_pseudo_label=sample.source_pseudo_label[:1])
    batch = make_collate(0.5, 5.0)([sample, fewer])
    assert batch.source_pseudo_label.shape == (2, len(names), 32, 32)
    assert (batch.source_pseudo_label[1, 1:] == NO_LABEL).all() and torch.equal(batch.source_pseudo_label[1, 0], sample.source_pseudo_label[0])


def test_the_attention_loss_is_the_matched_cross_entropy_of_the_source_tokens():
    torch.manual_seed(0)
    attention = torch.softmax(torch.randn(1, 3, 2, 2, 2), dim=1).requires_grad_()  # [B, K, V, h, w]
    labels = torch.randint(0, 3, (1, 2, 4, 4))
    train_cfg = load_preset("tabletop-small", {"train": {"pseudo_label_weight": 0.0, "pseudo_label_attention_weight": 2.0}}).train
    batch = SimpleNamespace(source_pseudo_label=labels, target_pseudo_label=None)
    loss = _self_training(None, attention, batch, train_cfg)
    token_probs = attention.permute(0, 2, 3, 4, 1).reshape(1, 8, 3)
    assert loss.item() == pytest.approx(2.0 * pseudo_label_loss(token_probs, token_pseudo_labels(labels, (2, 2))).item(), rel=1e-6)
    loss.backward()
    assert attention.grad.abs().sum() > 0


@pytest.mark.slow  # two 4-step tiny runs
def test_the_attention_loss_alone_trains_the_model(labels_dir, data_dir, tmp_path):
    def run(name, attention_weight, pseudo_labels):
        config = tmp_path / f"{name}.yaml"
        overrides = {"pseudo_label_weight": 0.0, "pseudo_label_attention_weight": attention_weight}
        config.write_text(yaml.safe_dump({**TINY, "train": {**TINY["train"], **overrides}}))
        out = tmp_path / name
        train(TrainOptions(preset="tabletop-small", data=data_dir, out=out, config=config, steps=4, pseudo_labels=pseudo_labels))
        return torch.load(latest_checkpoint(out), weights_only=True)["model"]

    with_loss, without = run("attention", 1.0, labels_dir), run("without", 0.0, None)
    assert any(not torch.equal(without[name], with_loss[name]) for name in without if name.startswith("slot_attention"))
