"""A tiny SlotLifter overfits one analytic multi-view scene: the whole model can learn."""

from __future__ import annotations

import dataclasses
import math

import torch
from model_fixtures import ring_cameras, tiny_config

from slotlifter_node.geometry.rays import camera_grid_rays
from slotlifter_node.model.slotlifter import SlotLifter
from slotlifter_node.types import Rays, SourceViews

SPHERES = (  # centre, radius, albedo
    ((0.35, 0.0, 0.0), 0.35, (0.9, 0.2, 0.1)),
    ((-0.35, 0.25, 0.05), 0.3, (0.1, 0.3, 0.9)),
)
FLOOR_Z, FLOOR_GREY = -0.35, 0.35
LIGHT = torch.nn.functional.normalize(torch.tensor([0.3, -0.5, 1.0]), dim=0)
NEAR, FAR = 1.5, 5.5  # every pixel's first surface lies in between
STEPS, RAYS_PER_STEP = 250, 128


def trace(origins: torch.Tensor, directions: torch.Tensor) -> torch.Tensor:
    """[..., 3] rays -> [..., 3] colour of two Lambertian spheres on a grey floor (black sky)."""
    nearest = torch.full(origins.shape[:-1], float("inf"))
    colour = torch.zeros(origins.shape)
    for centre, radius, albedo in SPHERES:
        offset = origins - torch.tensor(centre)
        b = (offset * directions).sum(-1)
        discriminant = b**2 - (offset * offset).sum(-1) + radius**2
        t = -b - discriminant.clamp(min=0).sqrt()
        hit = (discriminant > 0) & (t > 0) & (t < nearest)
        normal = torch.nn.functional.normalize(offset + t[..., None] * directions, dim=-1)
        shade = 0.4 + 0.6 * (normal @ LIGHT).clamp(min=0)
        colour = torch.where(hit[..., None], shade[..., None] * torch.tensor(albedo), colour)
        nearest = torch.where(hit, t, nearest)
    t_floor = (FLOOR_Z - origins[..., 2]) / directions[..., 2]
    on_floor = (t_floor > 0) & (t_floor < nearest)
    return torch.where(on_floor[..., None], torch.full_like(colour, FLOOR_GREY), colour)


def _psnr(prediction: torch.Tensor, target: torch.Tensor) -> float:
    return -10.0 * math.log10(float((prediction - target).pow(2).mean()))


def test_tiny_model_overfits_one_scene():
    # these tensors are so small that a second thread only adds contention on a shared machine
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        _overfit_one_scene()
    finally:
        torch.set_num_threads(threads)


def _overfit_one_scene():
    torch.manual_seed(0)
    views, height, width = 4, 32, 32
    intrinsics, poses = ring_cameras(views, height, width, radius=2.0, elevation=2.0, focal_ratio=1.5)
    origins, directions = camera_grid_rays(intrinsics, poses, height, width)  # [V, H*W, 3]
    colours = trace(origins, directions)
    source = SourceViews(colours.transpose(1, 2).reshape(1, views, 3, height, width), intrinsics[None], poses[None], torch.ones(1, views, dtype=torch.bool))

    config = tiny_config(slot_drop_path=0.0)
    # wider than tiny_config, and a smaller spacing scale: with 16 points a ray the paper's 25
    # makes the first sample opaque at initialisation, which only slows this short run down
    config = dataclasses.replace(
        config,
        slot_attention=dataclasses.replace(config.slot_attention, slot_dim=64),
        lifting=dataclasses.replace(config.lifting, point_dim=32),
        sampling=dataclasses.replace(config.sampling, num_points=16, spacing_scale=3.0),
    )
    model = SlotLifter(config).train()
    optimiser = torch.optim.Adam(model.parameters(), lr=2e-3)
    generator = torch.Generator().manual_seed(0)
    all_origins, all_directions, all_colours = origins.reshape(-1, 3), directions.reshape(-1, 3), colours.reshape(-1, 3)
    for _ in range(STEPS):
        pick = torch.randint(0, len(all_origins), (RAYS_PER_STEP,), generator=generator)
        rays = Rays(all_origins[pick][None], all_directions[pick][None], torch.full((1, RAYS_PER_STEP), NEAR), torch.full((1, RAYS_PER_STEP), FAR))
        output = model.render_rays(model.encode_scene(source), rays, generator=generator)
        loss = (output.rgb[0] - all_colours[pick]).pow(2).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()

    model.eval()
    with torch.no_grad():
        rays = Rays(origins[:1], directions[:1], torch.full((1, height * width), NEAR), torch.full((1, height * width), FAR))
        rendered = model.render_rays(model.encode_scene(source), rays, chunk_size=512).rgb[0]
    baseline = _psnr(colours[0].mean(dim=0).expand_as(colours[0]), colours[0])  # the best constant image: ~18.5 dB
    psnr = _psnr(rendered, colours[0])
    assert psnr > 21.0 and psnr > baseline + 2.5, f"PSNR {psnr:.2f} dB after {STEPS} steps (constant image: {baseline:.2f} dB)"
