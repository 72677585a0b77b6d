"""Shared helpers for the model tests (imported by them): a tiny configuration, cameras on a ring."""

from __future__ import annotations

import numpy as np
import torch

from slotlifter_node.cpu_runtime import configure_cpu_runtime
from slotlifter_node.geometry.camera import look_at
from slotlifter_node.geometry.rays import camera_grid_rays
from slotlifter_node.model.config import (
    DecoderConfig,
    EncoderConfig,
    LiftingConfig,
    ModelConfig,
    SamplingConfig,
    SlotAttentionConfig,
)
from slotlifter_node.types import Rays, SourceViews

configure_cpu_runtime()


def tiny_config(num_fine_points: int = 0, view_aggregation: str = "mean_var", slot_drop_path: float = 0.2,
                beyond_paper: bool = False, colour_blending: bool = False, backdrop_grid: int = 0,
                density_correction: int = 0, unseen_fill: bool = False, separate_appearance: bool = False) -> ModelConfig:
    """beyond_paper: the encoder's input skip and detail map and the decoder's lifted colour on
    (each starts as the paper's model); colour_blending: the decoder's colour blending on;
    backdrop_grid: the decoder's backdrop colour probe grid; density_correction: its hidden width;
    unseen_fill: the decoder's fill of the points no source view sees; separate_appearance: a
    second decoder for the colour."""
    return ModelConfig(
        encoder=EncoderConfig(feature_dim=16, stem_width=8, stage_widths=(8, 16, 32), stage_blocks=(1, 1, 1), input_skip=beyond_paper,
                              detail_map=beyond_paper),
        slot_attention=SlotAttentionConfig(num_slots=4, slot_dim=32, drop_path=slot_drop_path),
        lifting=LiftingConfig(point_dim=16, view_aggregation=view_aggregation),
        decoder=DecoderConfig(num_blocks=2, colour_hidden=16, colour_layers=2, lifted_colour=beyond_paper,
                              colour_blending=colour_blending, colour_blend_hidden=8, backdrop_grid=backdrop_grid,
                              density_correction=density_correction, unseen_fill=unseen_fill,
                              separate_appearance=separate_appearance),
        sampling=SamplingConfig(num_points=8, num_fine_points=num_fine_points),
    )


def ring_cameras(
    num_views: int, height: int, width: int, radius: float = 2.5, elevation: float = 1.2, focal_ratio: float = 1.2
) -> tuple[torch.Tensor, torch.Tensor]:
    """[V, 3, 3] intrinsics and [V, 4, 4] cam_to_world of cameras on a ring looking at the origin."""
    angles = 2 * np.pi * np.arange(num_views) / num_views + 0.3
    poses = np.stack([look_at(np.array([radius * np.cos(a), radius * np.sin(a), elevation]), np.zeros(3)) for a in angles])
    focal = focal_ratio * width
    intrinsics = np.array([[focal, 0.0, width / 2], [0.0, focal, height / 2], [0.0, 0.0, 1.0]])
    return torch.tensor(np.broadcast_to(intrinsics, (num_views, 3, 3)).copy(), dtype=torch.float32), torch.tensor(poses, dtype=torch.float32)


def random_source(batch: int, views: int, height: int = 32, width: int = 32, seed: int = 0) -> SourceViews:
    generator = torch.Generator().manual_seed(seed)
    intrinsics, poses = ring_cameras(views, height, width)
    return SourceViews(
        images=torch.rand(batch, views, 3, height, width, generator=generator),
        intrinsics=intrinsics.expand(batch, -1, -1, -1).clone(),
        cam_to_world=poses.expand(batch, -1, -1, -1).clone(),
        view_mask=torch.ones(batch, views, dtype=torch.bool),
    )


def rays_of_view(source: SourceViews, view: int, near: float = 1.0, far: float = 4.0) -> Rays:
    """Every pixel ray of one source view of each scene."""
    height, width = source.image_size
    origins, directions = camera_grid_rays(source.intrinsics[:, view], source.cam_to_world[:, view], height, width)
    shape = origins.shape[:2]
    return Rays(origins, directions, torch.full(shape, near), torch.full(shape, far))
