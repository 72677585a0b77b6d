"""Run configuration around the model: the data it sees and the schedule it trains on.

A `Preset` bundles the three parts a run needs (model architecture, data, training schedule);
the named presets and the YAML override / checkpoint round trip live in `model.presets`.
All distances are in model units (see `geometry.scene_box.SceneBox`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from slotlifter_node.config_checks import require_positive
from slotlifter_node.model.config import ModelConfig


@dataclass(frozen=True)
class DataConfig:
    """What the model is fed."""

    image_size: tuple[int, int] = (128, 128)
    """(H, W) the source images are resized to: the encoder's input (training and inference)."""
    target_size: tuple[int, int] | None = None
    """(H, W) of the training and evaluation target views; None = `image_size`. Smaller than
    `image_size` gives slot attention a finer token grid at no extra rendering cost."""
    num_source_views: int = 1
    """Source views encoded per scene (the others are target views)."""
    near: float = 6.0 / 7.0
    """Ray start, model units."""
    far: float = 20.0 / 7.0
    """Ray end, model units; rendered depth of empty rays."""

    def __post_init__(self) -> None:
        if len(self.image_size) != 2 or min(self.image_size) <= 0:
            raise ValueError(f"DataConfig.image_size must be two positive ints (H, W), got {self.image_size!r}")
        if self.target_size is not None and (len(self.target_size) != 2 or min(self.target_size) <= 0):
            raise ValueError(f"DataConfig.target_size must be None or two positive ints (H, W), got {self.target_size!r}")
        if self.num_source_views <= 0:
            raise ValueError(f"DataConfig.num_source_views must be positive, got {self.num_source_views}")
        if not 0.0 <= self.near < self.far:
            raise ValueError(f"DataConfig: need 0 <= near < far, got near={self.near}, far={self.far}")


@dataclass(frozen=True)
class TrainConfig:
    """Optimisation schedule (spec section 4, Tab. A.1). Steps count optimiser steps."""

    scene_batch: int = 4
    """Scenes per optimiser step."""
    ray_batch: int = 1024
    """Target rays sampled per scene per step."""
    max_steps: int = 250_000
    optimizer: Literal["lion", "adamw"] = "lion"
    """Lion as in the paper, or AdamW."""
    lr: float = 5e-5
    """Peak learning rate."""
    weight_decay: float = 1e-3
    warmup_steps: int = 10_000
    """Linear learning-rate warm-up."""
    lr_half_life: int = 50_000
    """Steps for the exponential decay to halve the learning rate."""
    min_lr_factor: float = 0.02
    """Floor of the decayed learning rate, as a fraction of `lr`."""
    grad_clip: float = 0.5
    """Global gradient-norm clip."""
    slot_noise_steps: int = 30_000
    """Slot-initialisation noise sigma is cosine-annealed from 1 to 0 over these steps."""
    lift_anneal_steps: int = 30_000
    """Random-projection keep ratio rises (1 - cosine 0.99 -> 0) to 1 over these steps."""
    lift_keep_start: float = 0.01
    """Fraction of rays that get lifted features at step 0."""
    locality_steps: int = 50_000
    """The background-box locality constraint is on for the first this many steps."""
    background_box: float = 0.64
    """Half-extent of the locality box, model units."""
    background_floor: float | None = None
    """Points below this height (model units) are outside the locality box too (None: no floor)."""
    colour_loss_weight: float = 1.0
    """Weight of the colour MSE (the paper's only loss). 0 suits a model whose colour another
    decoder renders (`decoder.separate_appearance`): its partition then answers to depth and
    pseudo-labels alone, not to how well it renders."""
    depth_loss_weight: float = 0.0
    """Weight of an optional depth loss where ground-truth depth exists (off in the paper)."""
    slot_guidance_weight: float = 0.0
    """Weight of the slot-guidance loss on slot attention's partition (`training.slot_guidance`;
    needs source depth; off in the paper)."""
    slot_guidance_position_weight: float = 1.0
    """How much 3D position (model units) counts against colour ([0, 1]) in that partition."""
    slot_guidance_render_weight: float = 0.0
    """Weight of the rendering part of slot guidance (rendered slots follow slot attention's)."""
    slot_guidance_distill_weight: float = 0.0
    """Weight of the reverse: slot attention's weights follow the rendered slots (detached)."""
    slot_guidance_slot_cost: float = 0.0
    """Price of each object slot a scene uses in that partition (k-means alone always gains by
    splitting an object over the spare slots)."""
    slot_guidance_steps: int = 250_000
    """The slot-guidance loss is on for the first this many steps."""
    pseudo_label_weight: float = 0.0
    """Weight of the cross-entropy of rendered slots against pseudo-labels (`training.pseudo_labels`:
    a model's own segmentation of the training views, refined with their images; self-training,
    label free; needs `slotlifter train --pseudo-labels DIR`; off in the paper)."""
    pseudo_label_attention_weight: float = 0.0
    """Weight of the same cross-entropy on slot attention's last-iteration weights over the source
    views' tokens, each labelled by its centre pixel: it trains the binding of objects to slots
    itself, which the rendered loss reaches only through the decoder (only where the source
    views are labelled; its own label-to-slot matching)."""
    pseudo_label_background_weight: float = 1.0
    """Weight of the rays labelled background in that loss, relative to object rays; the matching
    still reads every labelled ray. Below 1 the loss goes where FG-ARI scores; at 0 the object
    slots take the table (session 18 of the model card: 0.3 gave val FG-ARI +0.04, ARI -0.04)."""
    pseudo_label_object_balance: float = 0.0
    """Exponent that shifts that loss's weight from large objects' rays to small ones'
    (`training.pseudo_labels.object_balance_weights`; 0 = every object ray weighs the same, 1 =
    every object of a scene weighs the same in all). Session 27 of the model card: 0.5 and 1.0
    moved neither val FG-ARI nor the node's default mode, and the renders merged small objects at
    least as often as without."""
    pseudo_labelled_only: bool = False
    """Train on the scenes the pseudo-label folder labels only (else on all, labelled or not)."""
    depth_input_dropout: float = 0.0
    """For encoders with depth input: the chance that the encoder does not see a source view's
    depth in a training step, so that the model also serves cameras without depth."""
    trainable: tuple[str, ...] = ()
    """Names (prefixes, as in `model.named_parameters()`) of the parameters that train; the rest
    stays frozen. Empty: all train. E.g. the colour path alone, so a fine-tune cannot change the
    partition: decoder.slot_to_point, decoder.lifted_to_colour, decoder.colour_mlp."""
    ray_views: Literal["all", "source", "novel"] = "all"
    """Camera roles training rays are drawn from ('all': source and novel, as the paper samples its target views)."""
    object_ray_fraction: float = 0.0
    """Fraction of each scene's training rays drawn from pixels whose measured surface (target
    depth) lies inside the locality box, i.e. on the objects; the rest are drawn uniformly. Label
    free: depth and the box only. Drawn uniformly, about nine rays in ten land on the table, which
    the locality box already gives the background slot, and few on the edges between objects."""
    boundary_ray_fraction: float = 0.0
    """Fraction of each scene's training rays drawn from the pixels where the pseudo-labels put two
    objects next to each other (on top of `object_ray_fraction`; needs --pseudo-labels): the
    partition's errors sit where touching objects meet, and few rays land there otherwise."""
    per_object_ray_fraction: float = 0.0
    """Fraction of each scene's training rays drawn so that every object the pseudo-labels mark in
    a view gets the same share, whatever its size (on top of the two above; needs --pseudo-labels):
    drawn by area, objects under 30 pixels get few rays and are merged into a neighbour in two of
    three cases (model card, session 44). Measured in session 46: with 0.2 of the rays per object
    fewer small objects were found, not more (model card), so no preset uses it."""
    seed: int = 0
    """Seeds the model's initialisation, the data order and the rays each step draws."""
    log_every: int = 25
    """TensorBoard scalars every this many steps."""
    val_every: int = 1000
    """Validation (FG-ARI, PSNR... on `val_scenes` val scenes, logged with image panels) every this many steps."""
    val_scenes: int = 4
    """Val scenes scored at each validation (one source and one novel view each)."""
    checkpoint_every: int = 1000
    """Checkpoint every this many steps (and on SIGINT/SIGTERM, and at the end)."""
    keep_checkpoints: int = 3
    """Step checkpoints kept in RUN/checkpoints (older ones are deleted; best.pt is kept apart)."""

    def __post_init__(self) -> None:
        require_positive(
            self, "scene_batch", "ray_batch", "max_steps", "lr", "lr_half_life", "grad_clip", "background_box",
            "log_every", "val_every", "val_scenes", "checkpoint_every", "keep_checkpoints",
        )
        for name in ("weight_decay", "warmup_steps", "slot_noise_steps", "lift_anneal_steps", "locality_steps", "colour_loss_weight",
                     "depth_loss_weight",
                     "slot_guidance_weight", "slot_guidance_position_weight", "slot_guidance_render_weight",
                     "slot_guidance_distill_weight", "slot_guidance_slot_cost", "slot_guidance_steps", "pseudo_label_weight",
                     "pseudo_label_attention_weight", "pseudo_label_background_weight", "pseudo_label_object_balance"):
            if getattr(self, name) < 0:
                raise ValueError(f"TrainConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        for name in ("min_lr_factor", "lift_keep_start", "depth_input_dropout", "object_ray_fraction", "boundary_ray_fraction",
                     "per_object_ray_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"TrainConfig.{name} must be in [0, 1], got {getattr(self, name)!r}")
        if self.object_ray_fraction + self.boundary_ray_fraction + self.per_object_ray_fraction > 1.0:
            raise ValueError(
                f"TrainConfig: object_ray_fraction {self.object_ray_fraction} + boundary_ray_fraction {self.boundary_ray_fraction}"
                f" + per_object_ray_fraction {self.per_object_ray_fraction} exceeds 1"
            )


@dataclass(frozen=True)
class Preset:
    """Everything a run is configured by; saved with every checkpoint."""

    name: str
    model: ModelConfig
    data: DataConfig
    train: TrainConfig

    def __post_init__(self) -> None:
        if self.model.lifting.view_aggregation == "single" and self.data.num_source_views != 1:
            raise ValueError(
                f"preset {self.name!r}: model.lifting.view_aggregation 'single' needs data.num_source_views 1, "
                f"got {self.data.num_source_views} (use 'mean_var')"
            )
