"""Does slot guidance prefer the true object partition? Does the background slot see the table?
Does slot attention learn the partition sooner when the encoder reads depth?

    python tools/probe_guidance.py slot-cost --data data/tabletop-64 --scenes 25
    python tools/probe_guidance.py background --checkpoint models/slotlifter-tabletop.pt --data data/tabletop-64
    python tools/probe_guidance.py encoder-depth --data data/tabletop-64 --steps 600 --seeds 0 1
    python tools/probe_guidance.py token-ari --checkpoint A.pt B.pt --data data/tabletop-64 --scenes 10

slot-cost: scores the ground-truth token partition of val scenes with the guidance loss
(`training.slot_guidance`) against the same partition with its largest object cut in two, and
with two objects merged, for several `slot_guidance_slot_cost` values; prints how often the truth wins.

background: for test scenes, the mean ground-truth colour of background pixels in a novel view
beside the rendered one, and how much the background slot differs between scenes.

encoder-depth: trains only the encoder and slot attention of a fresh tabletop-small model on the
slot-guidance loss (Adam 1e-3, 2 scenes a step), once with RGB input and once with depth input
(`encoder.depth_input`), and prints slot attention's token FG-ARI on 10 val scenes every 100 steps.

token-ari: slot attention's own token FG-ARI of trained checkpoints on val scenes, to tell a
partition that slot attention lost from one that only the rendering lost.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from sklearn.metrics import adjusted_rand_score

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.data.datasets import make_collate
from slotlifter_node.model.presets import load_preset
from slotlifter_node.model.slotlifter import SlotLifter
from slotlifter_node.training import checkpoint as ckpt
from slotlifter_node.training.slot_guidance import slot_guidance_loss
from slotlifter_node.training.trainer import split_dataset
from slotlifter_node.types import LocalityBox

COSTS = (0.0, 0.1, 0.2, 0.3, 0.5, 0.8, 1.2)


def _token_labels(scene, token_size: int) -> torch.Tensor:
    """[V, h, w] object index per token (0 = background, 1.. = objects), nearest-sampled."""
    views = [view for view in scene.views if view.role == "source"]
    instance = torch.stack([view.target.instance.reshape(view.height, view.width) for view in views]).float()
    instance = F.interpolate(instance[:, None], size=(token_size, token_size), mode="nearest")[:, 0].long()
    labels = torch.zeros_like(instance)
    for index, object_id in enumerate(i for i in instance.unique().tolist() if i != 0):
        labels[instance == object_id] = index + 1
    return labels


def _cut_largest(labels: torch.Tensor) -> torch.Tensor:
    """The largest object cut in two across its longer image extent, the far half a new slot."""
    largest = max(range(1, int(labels.max()) + 1), key=lambda j: int((labels == j).sum()))
    view, row, col = torch.nonzero(labels == largest, as_tuple=True)
    along = col if (col.max() - col.min()) >= (row.max() - row.min()) else row
    far = along > along.float().median()
    cut = labels.clone()
    cut[view[far], row[far], col[far]] = int(labels.max()) + 1
    return cut


def probe_slot_cost(data: Path, scenes: int) -> None:
    preset = load_preset("tabletop-small")
    train, num_slots = preset.train, preset.model.slot_attention.num_slots
    token_size = preset.data.image_size[0] // 4
    dataset = split_dataset(data, "val", preset)
    box = LocalityBox(train.background_box, train.background_floor)
    beats_cut, beats_merge, cut_scenes, merge_scenes = np.zeros(len(COSTS)), np.zeros(len(COSTS)), 0, 0
    for index in range(scenes):
        scene = dataset.full_scene(index)
        labels = _token_labels(scene, token_size)
        objects = int(labels.max())
        if not 0 < objects < num_slots:
            continue

        def loss(partition: torch.Tensor, cost: float) -> float:
            attention = F.one_hot(partition, num_slots).permute(3, 0, 1, 2)[None].float()  # [1, K, V, h, w]
            source = scene.source.batched()
            return slot_guidance_loss(attention, source, box, train.slot_guidance_position_weight, cost).item()

        truth = [loss(labels, cost) for cost in COSTS]
        if objects < num_slots - 1:
            cut = _cut_largest(labels)
            beats_cut += [t < loss(cut, cost) for t, cost in zip(truth, COSTS)]
            cut_scenes += 1
        if objects >= 2:
            merged = torch.where(labels == 2, 1, labels)
            beats_merge += [t < loss(merged, cost) for t, cost in zip(truth, COSTS)]
            merge_scenes += 1
    print("slot cost:                    ", "  ".join(f"{c:4.1f}" for c in COSTS))
    print(f"truth beats a cut ({cut_scenes} scenes): ", "  ".join(f"{v:4.2f}" for v in beats_cut / max(cut_scenes, 1)))
    print(f"truth beats a merge ({merge_scenes} scenes):", "  ".join(f"{v:4.2f}" for v in beats_merge / max(merge_scenes, 1)))


@torch.no_grad()
def probe_background(checkpoint: Path, data: Path, scenes: int) -> None:
    model, preset, _ = ckpt.load_checkpoint(checkpoint)
    model.eval()
    dataset = split_dataset(data, "test", preset)
    background_slots = []
    for index in range(scenes):
        scene = dataset.full_scene(index)
        encoding = model.encode_scene(scene.source.batched())
        background_slots.append(encoding.slots[0, 1])
        view = next(view for view in scene.views if view.role == "novel")
        rendered = model.render_rays(encoding, view.target.rays(dataset.near, dataset.far)).rgb[0]
        background = view.target.instance.reshape(-1) == 0
        truth = view.target.rgb.reshape(-1, 3)[background].mean(dim=0)
        print(f"scene {scene.scene_id}: background colour, true {np.round(truth.numpy(), 2)}, rendered {np.round(rendered[background].mean(dim=0).numpy(), 2)}")
    slots = torch.stack(background_slots)
    print(f"background slot: spread between scenes / its norm = {(slots.std(dim=0).norm() / slots.norm(dim=1).mean()).item():.3f}")


def probe_encoder_depth(data: Path, steps: int, seeds: list[int]) -> None:
    for seed in seeds:
        for depth_input in (False, True):
            curve = _guidance_only_curve(data, depth_input, steps, seed)
            print(f"{'depth' if depth_input else 'rgb':>5} input, seed {seed}: token FG-ARI " + "  ".join(f"{s}:{v:.3f}" for s, v in curve), flush=True)


def _guidance_only_curve(data: Path, depth_input: bool, steps: int, seed: int) -> list[tuple[int, float]]:
    preset = load_preset("tabletop-small", {"model": {"encoder": {"depth_input": depth_input}}})
    torch.manual_seed(seed)
    model = SlotLifter(preset.model)
    parameters = [*model.encoder.parameters(), *model.slot_attention.parameters()]
    optimizer = torch.optim.Adam(parameters, lr=1e-3)
    box = LocalityBox(preset.train.background_box, preset.train.background_floor)
    train, val = split_dataset(data, "train", preset), split_dataset(data, "val", preset)
    val_scenes = [val.full_scene(index) for index in range(10)]
    collate, draw = make_collate(preset.data.near, preset.data.far), np.random.default_rng(seed)
    curve = []
    for step in range(1, steps + 1):
        batch = collate([train[int(index)] for index in draw.integers(0, len(train), 2)])
        attention = model.encode_scene(batch.source, slot_noise=1.0).attention
        loss = slot_guidance_loss(attention, batch.source, box, preset.train.slot_guidance_position_weight)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(parameters, 0.5)
        optimizer.step()
        if step % 100 == 0:
            curve.append((step, _token_fg_ari(model, val_scenes)))
    return curve


@torch.no_grad()
def _token_fg_ari(model: SlotLifter, scenes) -> float:
    """Slot attention's own FG-ARI: argmax slot per token against the nearest-sampled instances."""
    model.eval()
    scores = []
    for scene in scenes:
        predicted = model.encode_scene(scene.source.batched()).attention[0].argmax(dim=0)  # [V, h, w]
        labels = _token_labels(scene, predicted.shape[-1])
        foreground = labels > 0
        scores.append(adjusted_rand_score(labels[foreground].numpy(), predicted[foreground].numpy()))
    model.train()
    return float(np.mean(scores))


def probe_token_ari(checkpoints: list[Path], data: Path, scenes: int) -> None:
    for path in checkpoints:
        model, preset, state = ckpt.load_checkpoint(path)
        val = split_dataset(data, "val", preset)
        print(f"{path} (step {state.step}): token FG-ARI {_token_fg_ari(model, [val.full_scene(i) for i in range(scenes)]):.3f} on {scenes} val scenes")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("probe", choices=["slot-cost", "background", "encoder-depth", "token-ari"])
    parser.add_argument("--data", type=Path, default=Path("data/tabletop-64"))
    parser.add_argument("--checkpoint", type=Path, nargs="+", default=[Path("models/slotlifter-tabletop.pt")])
    parser.add_argument("--scenes", type=int, default=None, help="scenes to probe (default: 25 val for slot-cost, 6 test for background)")
    parser.add_argument("--steps", type=int, default=600, help="encoder-depth: training steps per run (default: %(default)s)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1], help="encoder-depth: one run per seed and input (default: 0 1)")
    args = parser.parse_args()
    configure_cpu_runtime()
    if args.probe == "slot-cost":
        probe_slot_cost(args.data, args.scenes or 25)
    elif args.probe == "encoder-depth":
        probe_encoder_depth(args.data, args.steps, args.seeds)
    elif args.probe == "token-ari":
        probe_token_ari(args.checkpoint, args.data, args.scenes or 10)
    else:
        probe_background(args.checkpoint[0], args.data, args.scenes or 6)


if __name__ == "__main__":
    main()
