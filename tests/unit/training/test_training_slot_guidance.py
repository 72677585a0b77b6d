"""Slot guidance: token targets land on the measured surface; the loss prefers object partitions."""

from dataclasses import replace

import pytest
import torch

from slotlifter_node.training.slot_guidance import (
    attention_distill_loss,
    render_guidance_loss,
    slot_guidance_loss,
    slot_usage,
    surface_attention,
    token_targets,
)
from slotlifter_node.types import LocalityBox, SourceViews

SIZE = 16


def _one_view(depth_value: float) -> tuple[SourceViews, torch.Tensor]:
    """A camera at the origin looking along +z at a wall `depth_value` away; left half red, right
    half blue. Returns the view and its depth (the same tensor as `source.depth`, to edit)."""
    images = torch.zeros(1, 1, 3, SIZE, SIZE)
    images[..., 0, :, : SIZE // 2] = 1.0
    images[..., 2, :, SIZE // 2 :] = 1.0
    intrinsics = torch.tensor([[[[10.0, 0.0, SIZE / 2], [0.0, 10.0, SIZE / 2], [0.0, 0.0, 1.0]]]])
    depth = torch.full((1, 1, SIZE, SIZE), depth_value)
    return SourceViews(images, intrinsics, torch.eye(4)[None, None], torch.ones(1, 1, dtype=torch.bool), depth), depth


def test_token_points_lie_on_the_measured_plane_and_colours_are_pooled():
    source, _ = _one_view(2.0)
    colour, points = token_targets(source, (4, 4))
    assert colour.shape == points.shape == (1, 16, 3)
    torch.testing.assert_close(points[..., 2], torch.full((1, 16), 2.0))
    # the token grid's centres back-project to x = (u - cx) * z / f with u at pixel centres 2.5, 6.5, ...
    expected_x = (torch.tensor([2.5, 6.5, 10.5, 14.5]) - SIZE / 2) * 2.0 / 10.0
    torch.testing.assert_close(points[0, :4, 0], expected_x)
    assert colour[0, 0].tolist() == [1.0, 0.0, 0.0] and colour[0, 3].tolist() == [0.0, 0.0, 1.0]


def test_missing_depth_counts_as_background():
    source, depth = _one_view(2.0)
    depth[:] = float("nan")
    on_background = torch.zeros(1, 3, 1, 4, 4)
    on_background[:, 0] = 1.0
    elsewhere = torch.zeros(1, 3, 1, 4, 4)
    elsewhere[:, 1] = 1.0
    box = LocalityBox(5.0)
    assert slot_guidance_loss(on_background, source, box, 1.0) < 0.01
    assert slot_guidance_loss(elsewhere, source, box, 1.0) > 5.0


def test_colour_split_partition_beats_a_mixed_one_inside_the_box():
    source, _ = _one_view(2.0)
    box = LocalityBox(5.0)  # the whole wall is inside: every token is an object token
    split = torch.zeros(1, 3, 1, 4, 4)
    split[:, 1, ..., :2] = 1.0
    split[:, 2, ..., 2:] = 1.0
    mixed = torch.zeros(1, 3, 1, 4, 4)
    mixed[:, 1:] = 0.5
    assert slot_guidance_loss(split, source, box, 0.0) < 1e-3
    assert slot_guidance_loss(mixed, source, box, 0.0) > 0.4


def test_guidance_without_depth_is_a_clear_error():
    source, _ = _one_view(2.0)
    with pytest.raises(ValueError, match="needs the source views' depth"):
        slot_guidance_loss(torch.zeros(1, 3, 1, 4, 4), replace(source, depth=None), LocalityBox(5.0), 1.0)


def test_slot_usage_counts_slots_softly():
    mask = torch.ones(1, 4, dtype=torch.bool)
    one = torch.tensor([[[1.0, 1, 1, 1], [0, 0, 0, 0], [0, 0, 0, 0]]])
    halves = torch.tensor([[[1.0, 1, 0, 0], [0, 0, 1, 1], [0, 0, 0, 0]]])
    thirds = torch.full((1, 3, 4), 1 / 3)
    torch.testing.assert_close(slot_usage(one, mask), torch.tensor(1.0), atol=0.03, rtol=0)
    torch.testing.assert_close(slot_usage(halves, mask), torch.tensor(2**0.5), atol=0.03, rtol=0)
    torch.testing.assert_close(slot_usage(thirds, mask), torch.tensor(3**0.5), atol=0.03, rtol=0)


def test_a_slot_cost_keeps_one_plain_wall_in_one_slot():
    # one blue wall: k-means alone gains by cutting it in two along x; the slot cost says no
    source, depth = _one_view(2.0)
    source = SourceViews(torch.zeros_like(source.images), source.intrinsics, source.cam_to_world, source.view_mask, depth)
    box = LocalityBox(5.0)
    whole = torch.zeros(1, 3, 1, 4, 4)
    whole[:, 1] = 1.0
    cut = torch.zeros(1, 3, 1, 4, 4)
    cut[:, 1, ..., :2] = 1.0
    cut[:, 2, ..., 2:] = 1.0
    assert slot_guidance_loss(cut, source, box, 1.0) < slot_guidance_loss(whole, source, box, 1.0)
    assert slot_guidance_loss(cut, source, box, 1.0, 3.0) > slot_guidance_loss(whole, source, box, 1.0, 3.0)


def test_gradient_reaches_the_attention():
    source, _ = _one_view(2.0)
    logits = torch.zeros(1, 3, 1, 4, 4, requires_grad=True)
    slot_guidance_loss(torch.softmax(logits, dim=1), source, LocalityBox(5.0), 1.0).backward()
    assert logits.grad.abs().sum() > 0


def _rays_to_wall(source: SourceViews, pixels: torch.Tensor, wall_z: float):
    """Rays from the camera through pixels (N, 2) and their true distance to the wall z = wall_z."""
    from slotlifter_node.geometry.rays import pixel_rays

    origins, directions = pixel_rays(source.intrinsics[0, 0], source.cam_to_world[0, 0], pixels)
    return origins[None], directions[None], (wall_z / directions[:, 2])[None]


def _left_right_attention() -> torch.Tensor:
    """[1, 2, 1, 4, 4]: the left half of the one view in slot 0, the right half in slot 1."""
    attention = torch.zeros(1, 2, 1, 4, 4)
    attention[:, 0, ..., :2] = 1.0
    attention[:, 1, ..., 2:] = 1.0
    return attention


def test_render_guidance_wants_the_slot_that_holds_the_surface_point():
    source, _ = _one_view(2.0)
    origins, directions, distance = _rays_to_wall(source, torch.tensor([[2.0, 8.0], [14.0, 8.0]]), 2.0)
    surface, valid = surface_attention(_left_right_attention(), origins, directions, distance, source, 0.05)
    right = torch.tensor([[[0.99, 0.01], [0.01, 0.99]]])
    loss_right = render_guidance_loss(right, surface, valid)
    loss_wrong = render_guidance_loss(right.flip(-1), surface, valid)
    assert loss_right < 0.02
    assert loss_wrong > 4.0


def test_render_guidance_ignores_points_the_source_view_cannot_see():
    source, _ = _one_view(1.0)  # the view sees a surface at 1.0, in front of the rays' points at 2.0
    attention = torch.zeros(1, 2, 1, 4, 4)
    attention[:, 0] = 1.0
    origins, directions, distance = _rays_to_wall(source, torch.tensor([[2.0, 8.0]]), 2.0)
    wrong = torch.tensor([[[0.01, 0.99]]])
    surface, valid = surface_attention(attention, origins, directions, distance, source, 0.05)
    assert not valid.any() and render_guidance_loss(wrong, surface, valid) == 0
    distance[:] = float("nan")  # no surface along the ray: nothing to follow either
    surface, valid = surface_attention(attention, origins, directions, distance, _one_view(2.0)[0], 0.05)
    assert not valid.any() and render_guidance_loss(wrong, surface, valid) == 0


def test_each_direction_moves_only_its_follower():
    """Render guidance trains the rendering towards slot attention; distillation trains slot
    attention towards the rendering, and the rendered probabilities get no gradient from it."""
    source, _ = _one_view(2.0)
    origins, directions, distance = _rays_to_wall(source, torch.tensor([[2.0, 8.0], [14.0, 8.0]]), 2.0)
    logits = torch.zeros(1, 2, 1, 4, 4, requires_grad=True)
    rendered = torch.tensor([[[0.9, 0.1], [0.1, 0.9]]], requires_grad=True)
    for follow, follower, leader in ((render_guidance_loss, rendered, logits), (attention_distill_loss, logits, rendered)):
        surface, valid = surface_attention(logits.softmax(dim=1), origins, directions, distance, source, 0.05)
        follow(rendered, surface, valid).backward()
        assert follower.grad.abs().sum() > 0 and (leader.grad is None or leader.grad.abs().sum() == 0)
        logits.grad, rendered.grad = None, None
    # a step along distillation's gradient moves the attention towards the rendered partition
    surface, valid = surface_attention(logits.softmax(dim=1), origins, directions, distance, source, 0.05)
    attention_distill_loss(rendered, surface, valid).backward()
    stepped = (logits - 1.0 * logits.grad).softmax(dim=1)
    assert stepped[0, 0, 0, 2, 0] > 0.5 > stepped[0, 0, 0, 2, 3]
