"""Colour blending (decoder.colour_blending): which source colours reach a point, and when."""

from __future__ import annotations

import torch
from model_fixtures import random_source, rays_of_view

from slotlifter_node.model.decoder import ColourBlending
from slotlifter_node.model.lifting import ViewSamples, sample_views

POINT_DIM, VIEW_DIM = 4, 5  # values: RGB + 2 feature channels


def _samples(visible: torch.Tensor, cosine: torch.Tensor) -> ViewSamples:
    """Three views, N = 2 points, batch 1: view v shows colour (v + 1) / 4 in every channel."""
    values = torch.zeros(1, 3, 2, VIEW_DIM)
    values[..., :3] = (torch.arange(3.0) + 1)[None, :, None, None] / 4
    return ViewSamples(values, visible, cosine)


def _trusting_the_closest_view(share_logit: float) -> ColourBlending:
    """A blending that scores views by their ray cosine alone (sharply) and gives the blend the share sigmoid(share_logit)."""
    blending = ColourBlending(POINT_DIM, VIEW_DIM, hidden=1)
    with torch.no_grad():
        for parameter in blending.parameters():
            parameter.zero_()
        blending.view_score[0].weight[0, -1] = 1.0  # the cosine is the last per-view input
        blending.view_score[2].weight[0, 0] = 50.0
        blending.mix.bias.fill_(share_logit)
    return blending


def test_points_no_view_sees_keep_the_decoders_colour():
    blending = ColourBlending(POINT_DIM, VIEW_DIM, hidden=8)
    colour = torch.rand(1, 2, 3)
    out = blending(torch.randn(1, 2, POINT_DIM), _samples(torch.zeros(1, 3, 2, dtype=torch.bool), torch.ones(1, 3, 2)), colour)
    torch.testing.assert_close(out, colour)


def test_the_blend_takes_the_view_it_scores_highest_among_the_visible_ones():
    cosine = torch.tensor([[[0.2, 0.9], [0.9, 0.1], [0.5, 0.5]]])  # [B, V, N]: point 0 best seen by view 1, point 1 by view 0
    visible = torch.ones(1, 3, 2, dtype=torch.bool)
    colour = torch.zeros(1, 2, 3)
    blended = _trusting_the_closest_view(share_logit=30.0)(torch.zeros(1, 2, POINT_DIM), _samples(visible, cosine), colour)
    torch.testing.assert_close(blended, torch.tensor([[[0.5] * 3, [0.25] * 3]]))
    visible[0, 1, 0] = False  # view 1 cannot see point 0: the next best, view 2, takes over
    blended = _trusting_the_closest_view(share_logit=30.0)(torch.zeros(1, 2, POINT_DIM), _samples(visible, cosine), colour)
    torch.testing.assert_close(blended[0, 0], torch.tensor([0.75] * 3))


def test_the_share_mixes_blend_and_decoder_colour():
    cosine = torch.tensor([[[1.0, 1.0], [0.0, 0.0], [0.0, 0.0]]])
    colour = torch.full((1, 2, 3), 0.75)
    out = _trusting_the_closest_view(share_logit=0.0)(torch.zeros(1, 2, POINT_DIM), _samples(torch.ones(1, 3, 2, dtype=torch.bool), cosine), colour)
    torch.testing.assert_close(out, torch.full((1, 2, 3), 0.5))  # half view 0's 0.25, half the decoder's 0.75


def test_a_view_looking_along_the_target_ray_has_cosine_one():
    source = random_source(batch=1, views=2)
    rays = rays_of_view(source, view=0).slice(0, 20)
    points = rays.origins + 2.0 * rays.directions
    samples = sample_views(points, source, torch.zeros(1, 2, 16, 8, 8), directions=rays.directions)
    torch.testing.assert_close(samples.cosine[0, 0], torch.ones(20))
    assert (samples.cosine[0, 1] < 0.999).all()
    assert sample_views(points, source, torch.zeros(1, 2, 16, 8, 8)).cosine is None  # only blending asks for them
