"""Pseudo-labels: a model's own segmentation of training views, snapped to the camera images.

Why: `mask_refinement` lifts a 2D segmentation's FG-ARI by about 0.1-0.15 (model card, session
12), but only where a camera image exists, so novel views and the 3D partition behind the
clouds gain nothing. Self-training moves that gain into the model: render a trained model's slot
probabilities for the views of training scenes, refine them with each view's own image,
and train the decoder to render those labels (`pseudo_label_loss`). No ground truth is used:
only the model and the RGB images a rig records. `make_rgbd_pseudo_labels` labels without a
model, from each scene's depth and colour (`training.rgbd_labels`); `token_pseudo_labels` gives
slot attention's tokens their labels, for the same loss on its weights.

The folder's files: `data.pseudo_label_files`.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from torch import Tensor
from tqdm import tqdm

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.data.datasets import SceneRayDataset, open_scenes
from slotlifter_node.data.pseudo_label_files import (
    NO_LABEL,
    check_or_write_info,
    read_scene_labels,
    write_scene_labels,
)
from slotlifter_node.model.presets import load_preset
from slotlifter_node.perception.mask_refinement import MaskRefinement
from slotlifter_node.training.checkpoint import load_checkpoint
from slotlifter_node.training.evaluate import render_view
from slotlifter_node.training.rgbd_labels import RgbdSegmentation, segment_rgbd

_EPS = 1e-6


@torch.no_grad()
def make_pseudo_labels(
    checkpoint: Path, data: Path, out: Path, *, split: str = "train", start: int = 0, stop: int | None = None,
    roles: tuple[str, ...] = ("source",), refinement: MaskRefinement | None = None, chunk_size: int = 4096,
) -> int:
    """Label the views of the given camera roles (source, novel: a training scene's novel views
    have images too) of scenes [start, stop) of `split` with `checkpoint`'s refined segmentation.
    Returns the number of scenes whose file was written now (`label_scenes`).
    refinement: None = `MaskRefinement()`'s defaults."""
    refinement = refinement or MaskRefinement()
    configure_cpu_runtime()
    model, preset, state = load_checkpoint(checkpoint, map_location="cpu")
    model.eval()
    dataset = SceneRayDataset(open_scenes(data, split, num_source_views=preset.data.num_source_views), preset.data, ray_batch=1)
    info = {"checkpoint": str(checkpoint), "step": state.step, "data": str(data), "split": split, "refinement": asdict(refinement)}

    def label_scene(index: int, cameras: set[str]) -> dict[str, np.ndarray]:
        scene = dataset.full_scene(index)
        encoding = model.encode_scene(scene.source.batched())
        return {
            view.name: render_view(model, encoding, view, dataset.near, dataset.far, chunk_size, refinement, with_colour=False)
            .refined_segmentation.astype(np.uint8)
            for view in scene.views
            if view.name in cameras
        }

    return label_scenes(dataset, Path(out), info, start, stop, roles, label_scene)


def make_rgbd_pseudo_labels(
    preset: str, data: Path, out: Path, *, split: str = "train", start: int = 0, stop: int | None = None,
    roles: tuple[str, ...] = ("source",), segmentation: RgbdSegmentation | None = None,
) -> int:
    """Label the views of the given roles of scenes [start, stop) by `rgbd_labels.segment_rgbd`
    of all the scene's cameras, at `preset`'s target size. Returns the scenes written now."""
    segmentation = segmentation or RgbdSegmentation()
    data_config = load_preset(preset).data
    dataset = SceneRayDataset(open_scenes(data, split, num_source_views=data_config.num_source_views), data_config, ray_batch=1)
    info = {"rgbd": asdict(segmentation), "preset": preset, "data": str(data), "split": split}

    def label_scene(index: int, cameras: set[str]) -> dict[str, np.ndarray]:
        views = [dataset.resized_view(index, camera) for camera in dataset.scenes.meta(index).cameras]
        labels = segment_rgbd([camera for camera, _ in views], [v.rgb for _, v in views], [v.depth for _, v in views], segmentation)
        return {camera.name: label for (camera, _), label in zip(views, labels) if camera.name in cameras}

    return label_scenes(dataset, Path(out), info, start, stop, roles, label_scene)


def label_scenes(
    dataset: SceneRayDataset, out: Path, info: dict, start: int, stop: int | None, roles: tuple[str, ...], label_scene
) -> int:
    """Write label_scene(index, camera names) -> {camera: (H, W) uint8} for the cameras of the
    given roles of each scene [start, stop) (None: to the end) that `out` does not label yet, so a stopped job resumes and a later
    run can add the other role; `info` must match the folder's (`check_or_write_info`).
    Returns the number of scenes whose file was written now."""
    out.mkdir(parents=True, exist_ok=True)
    check_or_write_info(out, info)
    done = 0
    end = len(dataset) if stop is None else min(stop, len(dataset))
    for index in tqdm(range(start, end), desc="pseudo-labels", unit="scene"):
        meta = dataset.scenes.meta(index)
        labels = read_scene_labels(out, meta.scene_id)
        missing = {camera.name for camera, role in zip(meta.cameras, meta.roles) if role in roles and camera.name not in labels}
        if not missing:
            continue  # decided from the scene's metadata: a resumed job reads no images of finished scenes
        labels.update(label_scene(index, missing))
        write_scene_labels(out, meta.scene_id, labels)
        done += 1
    return done


def pseudo_label_loss(
    slot_probs: Tensor, labels: Tensor, background_weight: float = 1.0, object_balance: float = 0.0
) -> Tensor | None:
    """Cross-entropy of the rendered slot probabilities against pseudo-labels, after matching
    each scene's label ids to its slots (Hungarian, on the rays' summed log-probabilities).

    Why the matching: labels were made by another forward pass (other weights, maybe other slot
    noise), so label id k need not be slot k now; matching makes the loss blind to a relabelling.
    slot_probs [B, R, K]; labels [B, R] int64 slot ids (0 the background), NO_LABEL where none;
    background_weight: the weight of rays labelled 0 against 1 for object rays; object_balance:
    the exponent of `object_balance_weights` (0: every object ray weighs the same). Returns the
    weighted mean over labelled rays, None when no ray has weight.
    """
    log_probs = torch.log(slot_probs.float().clamp(min=_EPS))
    targets = torch.full_like(labels, NO_LABEL)
    for scene in range(labels.shape[0]):
        targets[scene] = _matched_targets(log_probs[scene].detach(), labels[scene])
    labelled = targets != NO_LABEL
    weights = torch.where(labels == 0, background_weight, 1.0)
    if object_balance > 0:
        weights = weights * object_balance_weights(labels, object_balance)
    weights = weights[labelled]
    if weights.sum() == 0:
        return None
    nll = -log_probs[labelled].gather(-1, targets[labelled][:, None])[:, 0]
    return (weights * nll).sum() / weights.sum()


def token_pseudo_labels(labels: Tensor, token_size: tuple[int, int]) -> Tensor:
    """[B, V, H, W] source-view labels -> [B, V*h*w] the label of each token's centre pixel, in
    the token order of slot attention's weights (view, row, column).

    Why one pixel and not a vote: a token that straddles two objects has no one label; as for
    `slot_guidance.token_targets`' surface points, the pixel under its centre decides."""
    height, width = labels.shape[-2:]
    rows = ((torch.arange(token_size[0], device=labels.device) + 0.5) * height / token_size[0]).long()
    cols = ((torch.arange(token_size[1], device=labels.device) + 0.5) * width / token_size[1]).long()
    return labels[:, :, rows][..., cols].flatten(1)


def object_balance_weights(labels: Tensor, exponent: float) -> Tensor:
    """[B, R] labels -> [B, R] weights: an object ray's weight goes as its label's ray count in
    the scene to the power -exponent, scaled so that the scene's object rays keep a mean of 1;
    1 for other rays.

    Why: a scene's rays fall on objects in proportion to their size, so a small object next to a
    large one adds little to the loss; a model self-trained with every ray alike merged more
    small objects into their neighbours than the model it learnt from (model card, session 27).
    Exponent 1 gives every object the same total weight in the scene."""
    weights = torch.ones(labels.shape, dtype=torch.float32, device=labels.device)
    for scene in range(labels.shape[0]):
        objects = labels[scene] > 0
        if not objects.any():
            continue
        _, label_of_ray, counts = labels[scene][objects].unique(return_inverse=True, return_counts=True)
        raw = counts.float().pow(-exponent)[label_of_ray]
        weights[scene, objects] = raw * (raw.numel() / raw.sum())
    return weights


def _matched_targets(log_probs: Tensor, labels: Tensor) -> Tensor:
    """log_probs [R, K], labels [R] -> [R] the slot each labelled ray should end in."""
    labelled = labels != NO_LABEL
    ids = labels[labelled].unique()
    if ids.numel() == 0:
        return torch.full_like(labels, NO_LABEL)
    one_hot = (labels[labelled][:, None] == ids[None]).to(log_probs.dtype)  # [R', L]
    gain = one_hot.T @ log_probs[labelled]  # [L, K]: summed log-probability of label l's rays in slot k
    rows, cols = linear_sum_assignment(gain.cpu().numpy(), maximize=True)
    slot_of = torch.full((int(ids.max()) + 1,), NO_LABEL, dtype=labels.dtype, device=labels.device)
    slot_of[ids[torch.as_tensor(rows, device=labels.device)]] = torch.as_tensor(cols, dtype=labels.dtype, device=labels.device)
    targets = torch.full_like(labels, NO_LABEL)
    targets[labelled] = slot_of[labels[labelled]]
    return targets
