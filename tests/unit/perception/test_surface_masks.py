"""perception.surface_masks: slot probabilities read on a segment around a measured surface."""

import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))  # tests/unit/model: model_fixtures
from model_fixtures import random_source, rays_of_view, tiny_config  # noqa: E402

from slotlifter_node.config import TrainConfig  # noqa: E402
from slotlifter_node.model.slotlifter import SlotLifter  # noqa: E402
from slotlifter_node.perception.surface_masks import SurfaceMasks, SurfaceRenderer  # noqa: E402
from slotlifter_node.types import Rays  # noqa: E402


@pytest.fixture(scope="module")
def scene():
    torch.manual_seed(0)
    model = SlotLifter(tiny_config()).eval()
    source = random_source(1, 2)
    with torch.no_grad():
        encoding = model.encode_scene(source)
    rays = rays_of_view(source, 0)
    return model, encoding, rays.origins[0], rays.directions[0]


def test_rays_without_a_measured_surface_keep_their_whole_ray_probabilities(scene):
    model, encoding, origins, directions = scene
    rays = len(origins)
    rendered = torch.softmax(torch.randn(rays, 4), dim=-1)
    found = torch.arange(rays) % 2 == 0
    renderer = SurfaceRenderer.of(model, TrainConfig(), SurfaceMasks(locality_box=False))
    probs = renderer.slot_probabilities(encoding, origins, directions, torch.full((rays,), 2.5), found, rendered, chunk_size=256)
    assert torch.equal(probs[~found], rendered[~found])
    assert not torch.allclose(probs[found], rendered[found])  # the segments were rendered: the check above can fail
    assert torch.allclose(probs.sum(dim=-1), torch.ones(rays), atol=1e-5)


def test_below_the_box_floor_every_surface_is_the_background_slots(scene):
    """Random weights give object slots density anywhere; a segment wholly below the locality
    box's floor may belong only to the background slot (0 of the probabilities)."""
    model, encoding, origins, directions = scene
    rays = len(origins)
    distance = torch.full((rays,), 2.5)
    below = (origins + directions * (distance + 0.05)[:, None])[:, 2].max().item()  # the segments' highest point
    found = torch.ones(rays, dtype=torch.bool)
    rendered = torch.full((rays, 4), 0.25)
    unboxed = SurfaceRenderer.of(model, TrainConfig(), SurfaceMasks(locality_box=False))
    assert unboxed.slot_probabilities(encoding, origins, directions, distance, found, rendered, 256)[:, 1:].max() > 0.1  # objects there without the box
    boxed = SurfaceRenderer.of(model, TrainConfig(background_box=10.0), SurfaceMasks(box_floor=below + 0.05))
    probs = boxed.slot_probabilities(encoding, origins, directions, distance, found, rendered, 256)
    with torch.no_grad():  # rays the random weights leave empty have no slot to read: left out
        segments = Rays(origins[None], directions[None], (distance - 0.05)[None], (distance + 0.05)[None])
        opaque = model.render_rays(encoding, segments, background_box=boxed.box).opacity[0] > 0.5
    assert opaque.sum() > rays // 4
    assert torch.allclose(probs[opaque, 0], torch.ones(int(opaque.sum())), atol=1e-5)


def test_settings_out_of_range_are_refused():
    with pytest.raises(ValueError, match="half_width > 0 and points >= 1"):
        SurfaceMasks(half_width=0.0)
    with pytest.raises(ValueError, match="half_width > 0 and points >= 1"):
        SurfaceMasks(points=0)
