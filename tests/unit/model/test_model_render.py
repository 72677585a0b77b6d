"""Sampling and volume rendering: sample placement, weights, analytic constant-density case, the backdrop colour,
the unseen points' fill."""

from __future__ import annotations

import math

import torch

from slotlifter_node.model.render import (
    backdrop_colour,
    background_slot_colour,
    composite,
    compositing_weights,
)
from slotlifter_node.model.sampling import (
    importance_samples,
    segment_lengths,
    stratified_samples,
)


def test_stratified_samples_one_per_bin_sorted():
    near, far = torch.full((2, 5), 1.0), torch.full((2, 5), 3.0)
    t = stratified_samples(near, far, 8, jitter=True, generator=torch.Generator().manual_seed(0))
    bins = ((t - 1.0) / 0.25).floor()
    assert torch.equal(bins, torch.arange(8.0).expand(2, 5, 8))
    centres = stratified_samples(near, far, 8, jitter=False)
    torch.testing.assert_close(centres[0, 0], 1.0 + 0.25 * (torch.arange(8.0) + 0.5))


def test_segment_lengths_tile_near_to_far():
    near, far = torch.full((1, 3), 0.5), torch.full((1, 3), 2.5)
    t = stratified_samples(near, far, 10, jitter=True, generator=torch.Generator().manual_seed(1))
    deltas = segment_lengths(t, near, far)
    assert (deltas > 0).all()
    torch.testing.assert_close(deltas.sum(dim=-1), far - near)


def test_importance_samples_concentrate_where_the_weight_is():
    near, far = torch.full((1, 1), 0.0), torch.full((1, 1), 4.0)
    t = stratified_samples(near, far, 16, jitter=False)
    weights = torch.zeros(1, 1, 16)
    weights[..., 10] = 1.0  # the segment around t = 2.625
    both = importance_samples(t, weights, near, far, 32, jitter=False)
    assert both.shape == (1, 1, 48)
    assert (both[..., 1:] >= both[..., :-1]).all()
    fine = both[~torch.isin(both, t)]
    inside = (fine >= 2.5) & (fine <= 2.75)
    assert inside.float().mean() > 0.9


def test_weights_sum_to_at_most_one():
    generator = torch.Generator().manual_seed(2)
    density = torch.rand(3, 50, 20, generator=generator) * torch.logspace(-3, 2, 20)
    near, far = torch.full((3, 50), 1.0), torch.full((3, 50), 5.0)
    t = stratified_samples(near, far, 20, jitter=True, generator=generator)
    weights = compositing_weights(density, t, near, far, spacing_scale=25.0)
    assert (weights >= 0).all()
    assert (weights.sum(dim=-1) <= 1.0 + 1e-6).all()
    assert weights.sum(dim=-1).max() > 0.99  # dense rays do saturate


def test_constant_density_gives_analytic_weights_and_depth():
    sigma, scale, near, far, points = 0.02, 25.0, 1.0, 3.0, 64
    near_t, far_t = torch.full((1, 1), near, dtype=torch.float64), torch.full((1, 1), far, dtype=torch.float64)
    t = stratified_samples(near_t, far_t, points, jitter=False)
    density = torch.full_like(t, sigma)
    weights = compositing_weights(density, t, near_t, far_t, scale)
    delta = (far - near) / points
    k = sigma * scale  # extinction per unit length
    index = torch.arange(points, dtype=torch.float64)
    expected = (1 - math.exp(-k * delta)) * torch.exp(-k * delta * index)
    torch.testing.assert_close(weights[0, 0], expected)
    # depth of a homogeneous medium: sum_i w_i t_i + T_far * far, in closed form over the bins
    out = composite(weights, torch.rand(1, 1, points, 3, dtype=torch.float64), torch.full((1, 1, points, 3), 1 / 3, dtype=torch.float64), t, far_t)
    transmitted = math.exp(-k * (far - near))
    expected_depth = float((expected * t[0, 0]).sum()) + transmitted * far
    assert abs(float(out.opacity) - (1 - transmitted)) < 1e-12
    assert abs(float(out.depth) - expected_depth) < 1e-12
    # and it approaches the continuous integral of k e^{-ks} (near + s) ds over [0, L], plus T far
    length = far - near
    continuous = near * (1 - transmitted) + (1 - transmitted * (1 + k * length)) / k + transmitted * far
    assert abs(float(out.depth) - continuous) < 1e-3


def test_instance_map_is_weighted_slot_mixture_renormalised():
    weights = torch.tensor([[[0.5, 0.25, 0.0]]])
    slot_weights = torch.tensor([[[[0.5, 0.5, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]]])  # [B, R, P, K+1=3]
    out = composite(weights, torch.zeros(1, 1, 3, 3), slot_weights, torch.tensor([[[1.0, 2.0, 3.0]]]), torch.tensor([[4.0]]))
    # slot 1 gets 0.5 * 0.5 = 0.25, slot 2 gets 0.25 * 1 = 0.25 -> renormalised 0.5 / 0.5
    torch.testing.assert_close(out.slot_probs, torch.tensor([[[0.5, 0.5]]]))
    torch.testing.assert_close(out.depth, torch.tensor([[0.5 * 1 + 0.25 * 2 + 0.25 * 4]]))


def test_backdrop_colour_weighs_the_rays_rendered_near_far():
    far = torch.full((1, 4), 5.0)
    depth = torch.tensor([[5.0, 4.75, 4.0, 5.0]])  # weights 1, 0.25, 0 (before the onset at 4.5), and a padded ray
    colours = torch.tensor([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.5, 0.5, 0.5]]])
    valid = torch.tensor([[True, True, True, False]])
    # alpha: weights 1.25 of the BACKDROP_EVIDENCE 2 it takes to trust the colour in full
    torch.testing.assert_close(backdrop_colour(depth, far, colours, valid), torch.tensor([[0.8, 0.2, 0.0, 0.625]]))
    torch.testing.assert_close(backdrop_colour(torch.full((1, 4), 2.0), far, colours, valid), torch.zeros(1, 4))


def test_the_background_shows_behind_a_ray_and_at_its_points_near_far_as_far_as_its_alpha_goes():
    t = torch.tensor([[[1.0, 4.75]]])  # a point well in front, one at weight 0.25 near far = 5
    weights = torch.tensor([[[0.5, 0.2]]])
    colour = torch.full((1, 1, 2, 3), 0.4)
    slots, far = torch.full((1, 1, 2, 2), 0.5), torch.full((1, 1), 5.0)
    red = torch.tensor([1.0, 0.0, 0.0])
    out = composite(weights, colour, slots, t, far, torch.tensor([[[1.0, 0.0, 0.0, 1.0]]]))
    torch.testing.assert_close(out.rgb[0, 0], 0.5 * 0.4 + 0.2 * (0.75 * 0.4 + 0.25 * red) + 0.3 * red)
    half = composite(weights, colour, slots, t, far, torch.tensor([[[1.0, 0.0, 0.0, 0.5]]]))
    torch.testing.assert_close(half.rgb[0, 0], 0.5 * 0.4 + 0.2 * (0.875 * 0.4 + 0.125 * red) + 0.15 * red)
    unknown = composite(weights, colour, slots, t, far, torch.tensor([[[1.0, 0.0, 0.0, 0.0]]]))
    torch.testing.assert_close(unknown.rgb, composite(weights, colour, slots, t, far).rgb)


def test_background_slot_colour_weighs_the_rays_by_their_background_probability_before_far():
    far = torch.full((1, 4), 5.0)
    depth = torch.tensor([[2.0, 2.0, 5.0, 2.0]])  # the third ray is at far: the backdrop's, not the table's
    background = torch.tensor([[1.0, 0.5, 1.0, 1.0]])
    colours = torch.tensor([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.5, 0.5, 0.5]]])
    valid = torch.tensor([[True, True, True, False]])
    # weights 1 and 0.5: the mean (2/3 red, 1/3 green), alpha 1.5 of the evidence 2
    expected = torch.tensor([[2 / 3, 1 / 3, 0.0, 0.75]])
    torch.testing.assert_close(background_slot_colour(depth, far, background, colours, valid), expected)


def test_unseen_points_take_the_fill_by_their_background_weight_and_its_alpha():
    t = torch.tensor([[[1.0, 2.0, 3.0]]])
    weights = torch.tensor([[[0.2, 0.3, 0.4]]])
    colour = torch.full((1, 1, 3, 3), 0.4)
    # slot weights [empty, background, object]: points 0 and 1 on the background, point 2 half on an object
    slots = torch.tensor([[[[0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.5, 0.5]]]])
    far = torch.full((1, 1), 5.0)
    unseen = torch.tensor([[[True, False, True]]])  # point 1 some source view sees: it keeps its colour
    green = torch.tensor([0.0, 1.0, 0.0])
    out = composite(weights, colour, slots, t, far, None, (torch.tensor([[[0.0, 1.0, 0.0, 1.0]]]), unseen))
    torch.testing.assert_close(out.rgb[0, 0], 0.2 * green + 0.3 * 0.4 + 0.4 * (0.5 * 0.4 + 0.5 * green))
    half = composite(weights, colour, slots, t, far, None, (torch.tensor([[[0.0, 1.0, 0.0, 0.5]]]), unseen))
    torch.testing.assert_close(half.rgb[0, 0], 0.2 * (0.5 * 0.4 + 0.5 * green) + 0.3 * 0.4 + 0.4 * (0.75 * 0.4 + 0.25 * green))
    plain = composite(weights, colour, slots, t, far)
    for name in ("depth", "opacity", "slot_probs"):
        torch.testing.assert_close(getattr(out, name), getattr(plain, name))


def test_the_unseen_fill_fades_out_where_the_backdrop_takes_over():
    # one background point each at 0.5 far (table), 0.95 far (a quarter backdrop) and far (all backdrop)
    t = torch.tensor([[[2.5, 4.75, 5.0]]])
    weights = torch.tensor([[[0.2, 0.3, 0.4]]])
    colour = torch.full((1, 1, 3, 3), 0.4)
    slots = torch.tensor([[[[0.0, 1.0, 0.0]] * 3]])
    unseen = torch.ones(1, 1, 3, dtype=torch.bool)
    green = torch.tensor([0.0, 1.0, 0.0])
    out = composite(weights, colour, slots, t, torch.full((1, 1), 5.0), None, (torch.tensor([[[0.0, 1.0, 0.0, 1.0]]]), unseen))
    torch.testing.assert_close(out.rgb[0, 0], 0.2 * green + 0.3 * (0.25 * 0.4 + 0.75 * green) + 0.4 * 0.4)
