"""SlotLifter end to end on a tiny configuration: shapes, invariances, gradients, constraints."""

from __future__ import annotations

import dataclasses
import math

import pytest
import torch
from lion_pytorch import Lion
from model_fixtures import random_source, rays_of_view, tiny_config

from slotlifter_node.model.encoder import ResUNetEncoder, depth_input, encoder_input
from slotlifter_node.model.lifting import sample_views
from slotlifter_node.model.slotlifter import SlotLifter
from slotlifter_node.types import Rays, SceneEncoding, SourceViews


def _model(seed: int = 0, **config) -> SlotLifter:
    torch.manual_seed(seed)
    return SlotLifter(tiny_config(**config)).eval()


def test_shapes_of_every_stage():
    model = _model()
    source = random_source(batch=2, views=3, height=32, width=24)
    pixels = encoder_input(source)
    assert pixels.shape == (2, 3, 9, 32, 24)
    torch.testing.assert_close(pixels[:, :, 3:6].norm(dim=2), torch.ones(2, 3, 32, 24))  # unit directions
    torch.testing.assert_close(pixels[0, 1, 6:, 5, 7], source.cam_to_world[0, 1, :3, 3])  # camera centre
    features, detail = ResUNetEncoder(model.config.encoder)(pixels[0])
    assert features.shape == (3, 16, 8, 6) and detail is None  # 1/4 resolution

    encoding = model.encode_scene(source)
    assert encoding.features.shape == (2, 3, 16, 8, 6)
    assert encoding.slots.shape == (2, 5, 32)  # K=4 + empty
    assert encoding.attention.shape == (2, 4, 3, 8, 6)
    torch.testing.assert_close(encoding.attention.sum(dim=1), torch.ones(2, 3, 8, 6))  # softmax over slots

    rays = rays_of_view(source, view=0).slice(0, 50)
    out = model.render_rays(encoding, rays)
    assert out.rgb.shape == (2, 50, 3) and out.depth.shape == (2, 50) and out.opacity.shape == (2, 50)
    assert out.slot_probs.shape == (2, 50, 4) and out.coarse is None
    torch.testing.assert_close(out.slot_probs.sum(dim=-1), torch.ones(2, 50))
    assert ((out.rgb >= 0) & (out.rgb <= 1)).all() and ((out.opacity >= 0) & (out.opacity <= 1 + 1e-6)).all()


def test_the_options_beyond_the_paper_start_as_the_papers_model():
    plain, grown = _model(), _model(seed=1, beyond_paper=True)
    missing = set(grown.load_state_dict(plain.state_dict(), strict=False).missing_keys)
    assert {key for key in missing if not key.startswith("encoder.detail.")} == {
        "encoder.input_skip.weight", "encoder.input_skip.bias", "decoder.lifted_to_colour.weight", "decoder.lifted_to_colour.bias"}
    assert "encoder.detail.out_conv.weight" in missing
    source = random_source(batch=1, views=2)
    rays = rays_of_view(source, view=0).slice(0, 40)
    a, b = plain.render_rays(plain.encode_scene(source), rays), grown.render_rays(grown.encode_scene(source), rays)
    torch.testing.assert_close(a.rgb, b.rgb)
    torch.testing.assert_close(a.slot_probs, b.slot_probs)


def test_the_density_correction_starts_as_the_plain_model_and_scales_density_only():
    plain, corrected = _model(), _model(seed=1, density_correction=4)
    missing = set(corrected.load_state_dict(plain.state_dict(), strict=False).missing_keys)
    assert missing == {f"decoder.density_correction.mlp.{i}.{kind}" for i in (0, 2) for kind in ("weight", "bias")}
    source = random_source(batch=1, views=2)
    rays = rays_of_view(source, view=0).slice(0, 40)
    a, b = plain.render_rays(plain.encode_scene(source), rays), corrected.render_rays(corrected.encode_scene(source), rays)
    for name in ("rgb", "depth", "slot_probs"):
        torch.testing.assert_close(getattr(a, name), getattr(b, name))
    with torch.no_grad():
        corrected.decoder.density_correction.mlp[2].bias.fill_(math.log(3.0))
    inputs = (torch.randn(1, 16, 16), torch.randn(1, 16, 16), torch.randn(1, 5, 32), 8, None)
    before, after = plain.decoder(*inputs, with_colour=False), corrected.decoder(*inputs, with_colour=False)
    torch.testing.assert_close(after.density, 3.0 * before.density)
    torch.testing.assert_close(after.slot_weights, before.slot_weights)  # the partition stays


@pytest.mark.parametrize("activation", ["relu", "softplus"])
def test_a_softplus_density_lives_where_every_logit_is_negative_and_a_relu_one_dies(activation):
    config = tiny_config()
    decoder = SlotLifter(dataclasses.replace(config, decoder=dataclasses.replace(config.decoder, density_activation=activation))).decoder
    with torch.no_grad():  # every point's logit for every slot: ones . -ones / sqrt(D) < 0
        for layer, sign in ((decoder.to_query, 1.0), (decoder.to_key, -1.0)):
            layer.weight.zero_()
            layer.bias.fill_(sign)
    inputs = (torch.randn(1, 16, 16), torch.randn(1, 16, 16), torch.randn(1, 5, 32), 8, None)
    density = decoder(*inputs, with_colour=False).density
    density.sum().backward()
    if activation == "relu":
        assert torch.all(density == 0) and torch.all(decoder.to_key.bias.grad == 0)
    else:
        assert torch.all(density > 0) and decoder.to_key.bias.grad.abs().sum() > 0


def test_density_activation_must_be_relu_or_softplus():
    with pytest.raises(ValueError, match="density_activation"):
        dataclasses.replace(tiny_config().decoder, density_activation="sigmoid")


def test_the_backdrop_adds_no_parameters_and_shows_where_rays_are_transparent():
    plain, with_backdrop = _model(colour_blending=True), _model(colour_blending=True, backdrop_grid=2)
    with torch.no_grad():
        plain.decoder.log_density_scale.fill_(-6.0)  # a thin scene: rays leave some of the backdrop visible
    with_backdrop.load_state_dict(plain.state_dict())  # strict: the same tensors
    source = random_source(batch=1, views=2)
    rays = rays_of_view(source, view=0).slice(0, 40)
    encoding = with_backdrop.encode_scene(source)
    before, after = plain.render_rays(plain.encode_scene(source), rays), with_backdrop.render_rays(encoding, rays)
    backdrop = with_backdrop._probe_colours(with_backdrop.decoder, encoding, rays, None, None, None)
    assert ((backdrop[:, :3] > 0) & (backdrop[:, :3] < 1)).all() and backdrop[0, 3] > 0
    assert (after.rgb - before.rgb).abs().max() > 1e-3
    for name in ("depth", "opacity", "slot_probs"):
        torch.testing.assert_close(getattr(after, name), getattr(before, name))


def test_the_backdrop_is_what_the_source_views_show_beyond_far():
    model = _model(colour_blending=True, backdrop_grid=4)
    with torch.no_grad():
        model.decoder.log_density_scale.fill_(-30.0)  # an empty scene: every probe ray renders at far
    source = dataclasses.replace(random_source(batch=1, views=2), images=torch.zeros(1, 2, 3, 32, 32))
    source.images[0, 0, 1] = 1.0  # view 0 green, view 1 black
    rays = rays_of_view(source, view=0).slice(0, 8)
    torch.testing.assert_close(model._probe_colours(model.decoder, model.encode_scene(source), rays, None, None, None), torch.tensor([[0.0, 0.5, 0.0, 1.0]]))
    torch.testing.assert_close(model.render_rays(model.encode_scene(source), rays).rgb, torch.tensor([0.0, 0.5, 0.0]).expand(1, 8, 3))
    padded = dataclasses.replace(source, view_mask=torch.tensor([[True, False]]))
    torch.testing.assert_close(model._probe_colours(model.decoder, model.encode_scene(padded), rays, None, None, None), torch.tensor([[0.0, 1.0, 0.0, 1.0]]))


def test_the_unseen_fill_adds_no_parameters_and_needs_the_backdrop_probe():
    plain, filled = _model(colour_blending=True, backdrop_grid=2), _model(colour_blending=True, backdrop_grid=2, unseen_fill=True)
    filled.load_state_dict(plain.state_dict())  # strict: the same tensors
    source = random_source(batch=1, views=2)
    # rays of a camera turned away from the source views' frusta: most of their points no source view sees
    away = dataclasses.replace(source, cam_to_world=source.cam_to_world.clone())
    away.cam_to_world[:, 0, :3, :3] = -away.cam_to_world[:, 0, :3, :3]
    rays = rays_of_view(away, view=0).slice(0, 40)
    encoding = filled.encode_scene(source)
    probe = filled._probe_colours(filled.decoder, encoding, rays, None, None, None)
    assert probe.shape == (1, 8) and ((probe[:, 4:7] >= 0) & (probe[:, 4:7] <= 1)).all()
    torch.testing.assert_close(probe[:, :4], plain._probe_colours(plain.decoder, plain.encode_scene(source), rays, None, None, None))
    before, after = plain.render_rays(plain.encode_scene(source), rays), filled.render_rays(encoding, rays)
    assert (after.rgb - before.rgb).abs().max() > 1e-3
    for name in ("depth", "opacity", "slot_probs"):
        torch.testing.assert_close(getattr(after, name), getattr(before, name))
    with pytest.raises(ValueError, match="backdrop_grid"):
        tiny_config(colour_blending=True, unseen_fill=True)


def test_more_slot_iterations_take_the_same_weights_and_continue_the_same_updates():
    trained = _model()
    config = dataclasses.replace(trained.config, slot_attention=dataclasses.replace(trained.config.slot_attention, iterations=5))
    longer = SlotLifter(config).eval()
    longer.load_state_dict(trained.state_dict())  # strict: iterations add no tensors
    tokens = torch.randn(1, 12, trained.config.feature_dim)
    token_mask = torch.ones(1, 12, dtype=torch.bool)
    attention = trained.slot_attention
    initial = attention.initial_slots(1, noise=0.0)
    after_three, _ = attention(tokens, token_mask, initial)
    normed = attention.norm_tokens(tokens)
    expected = after_three
    for _ in range(2):
        expected, _ = attention._iterate(expected, attention.to_k(normed), attention.to_v(normed), token_mask)
    after_five, _ = longer.slot_attention(tokens, token_mask, initial)
    torch.testing.assert_close(after_five, expected)
    assert (after_five - after_three).abs().max() > 1e-4


def test_input_skip_starts_as_the_plain_encoder_and_lets_the_image_colour_through():
    torch.manual_seed(0)
    plain = ResUNetEncoder(tiny_config().encoder).eval()
    skipped = ResUNetEncoder(dataclasses.replace(tiny_config().encoder, input_skip=True)).eval()
    skipped.load_state_dict(plain.state_dict(), strict=False)
    pixels = torch.rand(2, 9, 32, 32) * 0.2 + 0.3
    brighter = pixels.clone()
    brighter[:, :3] += 0.3  # the same scene on a lighter table
    torch.testing.assert_close(skipped(pixels)[0], plain(pixels)[0])  # zero-initialised: the paper's network
    with torch.no_grad():
        skipped.input_skip.weight.normal_()
        through_skip = (skipped(brighter)[0] - plain(brighter)[0]) - (skipped(pixels)[0] - plain(pixels)[0])
    # a uniform colour change reaches every feature through the skip, whatever instance norm does to it
    expected = skipped.input_skip.weight[:, :3, 0, 0].sum(dim=1) * 0.3
    torch.testing.assert_close(through_skip, expected[None, :, None, None].expand_as(through_skip), atol=1e-5, rtol=1e-4)


def _depth_model(seed: int = 0) -> SlotLifter:
    torch.manual_seed(seed)
    config = tiny_config()
    return SlotLifter(dataclasses.replace(config, encoder=dataclasses.replace(config.encoder, depth_input=True))).eval()


def test_depth_input_is_each_pixels_surface_point_and_zero_without_depth():
    source = random_source(batch=1, views=2, height=8, width=6)
    depth = torch.full((1, 2, 8, 6), 2.0)
    depth[0, 1, 3, 4] = float("nan")
    channels = depth_input(dataclasses.replace(source, depth=depth))
    assert channels.shape == (1, 2, 4, 8, 6)
    # pixel (row 5, col 2) of view 0: its point is 2 units in front of the camera, along its ray
    points_cam = (channels[0, 0, :3, 5, 2] - source.cam_to_world[0, 0, :3, 3]) @ source.cam_to_world[0, 0, :3, :3]
    expected = torch.linalg.inv(source.intrinsics[0, 0]) @ torch.tensor([2.5, 5.5, 1.0]) * 2.0
    torch.testing.assert_close(points_cam, expected)
    assert channels[0, 0, 3].eq(1).all() and channels[0, 1, 3, 3, 4] == 0 and channels[0, 1, :, 3, 4].eq(0).all()
    assert depth_input(source).eq(0).all()  # no depth at all: zeros, the model still runs


def test_depth_input_starts_as_the_rgb_model_then_reads_the_depth():
    plain, with_depth = _model(), _depth_model(seed=1)
    assert with_depth.load_state_dict(plain.state_dict(), strict=False).missing_keys == ["encoder.depth_stem.weight"]
    source = random_source(batch=1, views=2)
    measured = dataclasses.replace(source, depth=torch.rand(1, 2, 32, 32) + 1.5)
    torch.testing.assert_close(with_depth.encode_scene(measured).features, plain.encode_scene(source).features)
    with torch.no_grad():
        with_depth.encoder.depth_stem.weight.normal_()
    nearer = dataclasses.replace(measured, depth=measured.depth * 0.8)
    assert not torch.allclose(with_depth.encode_scene(measured).features, with_depth.encode_scene(nearer).features)
    with pytest.raises(ValueError, match="depth: expected shape"):
        with_depth.encode_scene(dataclasses.replace(source, depth=torch.ones(1, 2, 16, 16)))


def test_detail_map_is_at_half_resolution_and_adds_to_what_points_read():
    source = random_source(batch=1, views=2)  # 32x32 images: features 8x8, detail 16x16
    model = _model(beyond_paper=True)
    encoding = model.encode_scene(source)
    feature_dim = model.config.feature_dim
    assert encoding.detail.shape == (1, 2, feature_dim, 16, 16) and encoding.features.shape[-2:] == (8, 8)
    # a point reads the feature map's value plus the detail map's, each sampled at its own resolution
    on_surface = rays_of_view(source, view=0)
    points = on_surface.origins + 2.0 * on_surface.directions  # one point a pixel of view 0
    step = torch.zeros_like(encoding.detail)
    step[..., 8:] = 1.0  # the right half of every view's detail map
    samples = sample_views(points, source, torch.zeros_like(encoding.features), step)
    sampled = samples.values
    assert samples.visible[0, 0].all()
    rows, columns = torch.arange(32).repeat_interleave(32), torch.arange(32).repeat(32)  # of each ray, row-major
    inner = (rows > 0) & (rows < 31) & (columns < 31)  # the outer pixels blend with grid_sample's zero padding
    right, left = inner & (columns >= 17), columns <= 14
    torch.testing.assert_close(sampled[0, 0, right, 3:], torch.ones(int(right.sum()), feature_dim))
    assert sampled[0, 0, left, 3:].abs().max() == 0


def test_coarse_to_fine_returns_both_passes_and_chunks_agree():
    model = _model(num_fine_points=6)
    source = random_source(batch=1, views=2)
    encoding = model.encode_scene(source)
    rays = rays_of_view(source, view=1).slice(0, 40)
    whole = model.render_rays(encoding, rays)
    chunked = model.render_rays(encoding, rays, chunk_size=16)
    assert whole.coarse is not None and whole.coarse.rgb.shape == (1, 40, 3)
    for name in ("rgb", "depth", "opacity", "slot_probs"):
        torch.testing.assert_close(getattr(chunked, name), getattr(whole, name))
        torch.testing.assert_close(getattr(chunked.coarse, name), getattr(whole.coarse, name))


def test_permuting_slots_permutes_instance_maps_only():
    model = _model()
    source = random_source(batch=1, views=2)
    encoding = model.encode_scene(source)
    rays = rays_of_view(source, view=0).slice(100, 160)
    order = torch.tensor([3, 1, 0, 2])  # of the K object/background slots
    permuted_slots = torch.cat([encoding.slots[:, :1], encoding.slots[:, 1:][:, order]], dim=1)
    permuted = dataclasses.replace(encoding, slots=permuted_slots)
    out, out_permuted = model.render_rays(encoding, rays), model.render_rays(permuted, rays)
    torch.testing.assert_close(out_permuted.slot_probs, out.slot_probs[..., order])
    for name in ("rgb", "depth", "opacity"):
        torch.testing.assert_close(getattr(out_permuted, name), getattr(out, name))


@pytest.mark.parametrize(
    "beyond_paper, colour_blending, backdrop_grid, density_correction", [(False, False, 0, 0), (True, False, 0, 0), (True, True, 0, 0), (True, True, 3, 4)]
)
def test_every_parameter_gets_a_finite_nonzero_gradient_after_a_step(beyond_paper, colour_blending, backdrop_grid, density_correction):
    # slot drop-path off: with 2 scenes it would drop the slot MLP of both 4 % of the time
    model = _model(
        num_fine_points=4, slot_drop_path=0.0, beyond_paper=beyond_paper, colour_blending=colour_blending, backdrop_grid=backdrop_grid,
        density_correction=density_correction,
    ).train()
    source = random_source(batch=2, views=2)
    rays = rays_of_view(source, view=0, near=0.5, far=4.5).slice(300, 500)
    optimiser = Lion(model.parameters(), lr=1e-4)
    generator = torch.Generator().manual_seed(0)
    for _ in range(2):  # the second backward is the one checked: after one optimiser step
        optimiser.zero_grad()
        encoding = model.encode_scene(source, slot_noise=0.5)
        out = model.render_rays(encoding, rays, lift_keep_ratio=0.5, background_box=0.5, generator=generator)
        loss = (out.rgb - 0.3).pow(2).mean() + (out.coarse.rgb - 0.3).pow(2).mean()
        loss.backward()
        optimiser.step()
    for name, parameter in model.named_parameters():
        assert parameter.grad is not None, f"{name}: no gradient"
        assert torch.isfinite(parameter.grad).all(), f"{name}: non-finite gradient"
        assert parameter.grad.abs().sum() > 0, f"{name}: zero gradient"


def test_locality_sends_outside_points_to_empty_or_background_slot():
    model = _model()
    source = random_source(batch=1, views=2)
    encoding = model.encode_scene(source)
    points = torch.cat([torch.rand(1, 64, 3) * 1.8 - 0.9, torch.rand(1, 64, 3) + 1.01], dim=1)  # inside, then outside box 1
    directions = torch.nn.functional.normalize(torch.randn(1, 128, 3), dim=-1)
    embedding = model.embedding(points, directions)
    lifted = model.lifting(sample_views(points, encoding.source, encoding.features))
    outside = (points.abs() > 1.0).any(dim=-1)
    # points_per_ray 1: each point its own ray, so the along-ray layers see no mixing
    decoded = model.decoder(lifted, embedding, encoding.slots, 1, outside)
    assert torch.equal(decoded.slot_weights[0, 64:, 2:], torch.zeros(64, 3))
    assert (decoded.slot_weights[0, :64, 2:].sum(dim=-1) > 0).all()
    # rendered: rays that stay outside the box have only the background among the K slots
    far_away = Rays(torch.tensor([[[3.0, 3.0, 3.0]]]), torch.tensor([[[0.0, 0.0, 1.0]]]), torch.tensor([[0.1]]), torch.tensor([[2.0]]))
    out = model.render_rays(encoding, far_away, background_box=1.0)
    assert out.slot_probs[0, 0, 0] > 0.999


def test_padded_views_are_ignored():
    model = _model()
    source = random_source(batch=1, views=2, seed=3)
    garbage = random_source(batch=1, views=1, seed=4)
    padded = SourceViews(
        images=torch.cat([source.images, garbage.images * float("nan")], dim=1),
        intrinsics=torch.cat([source.intrinsics, torch.zeros_like(garbage.intrinsics)], dim=1),
        cam_to_world=torch.cat([source.cam_to_world, garbage.cam_to_world], dim=1),
        view_mask=torch.tensor([[True, True, False]]),
    )
    rays = rays_of_view(source, view=0).slice(200, 260)
    plain_encoding, padded_encoding = model.encode_scene(source), model.encode_scene(padded)
    torch.testing.assert_close(padded_encoding.slots, plain_encoding.slots)
    plain, with_padding = model.render_rays(plain_encoding, rays), model.render_rays(padded_encoding, rays)
    for name in ("rgb", "depth", "opacity", "slot_probs"):
        torch.testing.assert_close(getattr(with_padding, name), getattr(plain, name))


@pytest.mark.parametrize("colour_blending, backdrop_grid", [(False, 0), (True, 0), (True, 3)])
def test_random_projection_masking_and_warm_start(colour_blending, backdrop_grid):
    model = _model(colour_blending=colour_blending, backdrop_grid=backdrop_grid)
    source = random_source(batch=1, views=2)
    encoding = model.encode_scene(source)
    rays = rays_of_view(source, view=0).slice(0, 30)
    none_kept = model.render_rays(encoding, rays, lift_keep_ratio=0.0)
    # without lifted features the rays see only slots and position (colour blending and backdrop included):
    # blank images give the same result
    blank = SceneEncoding(encoding.slots, torch.zeros_like(encoding.features), encoding.attention,
                          dataclasses.replace(source, images=torch.zeros_like(source.images)))
    torch.testing.assert_close(model.render_rays(blank, rays, lift_keep_ratio=0.0).rgb, none_kept.rgb)
    assert not torch.allclose(model.render_rays(encoding, rays).rgb, none_kept.rgb)
    warm = model.encode_scene(source, init_slots=encoding.slots[:, 1:])
    assert not torch.allclose(warm.slots, encoding.slots)
    assert torch.equal(warm.slots[:, 0], encoding.slots[:, 0])  # the empty slot is a parameter


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda s: dataclasses.replace(s, images=s.images[:, :, :2]), "SourceViews.images"),
        (lambda s: dataclasses.replace(s, view_mask=s.view_mask.float()), "view_mask must be bool"),
        (lambda s: dataclasses.replace(s, view_mask=torch.zeros_like(s.view_mask)), "at least one real view"),
    ],
)
def test_bad_source_views_fail_naming_the_field(change, message):
    with pytest.raises(ValueError, match=message):
        _model().encode_scene(change(random_source(batch=1, views=2)))


def test_single_view_lifting_rejects_several_views():
    with pytest.raises(ValueError, match="single"):
        _model(view_aggregation="single").encode_scene(random_source(batch=1, views=2))


@pytest.mark.parametrize("colour_blending, backdrop_grid", [(False, 0), (True, 0), (True, 3)])
def test_rendering_without_colour_changes_nothing_else(colour_blending, backdrop_grid):
    model = _model(num_fine_points=4, colour_blending=colour_blending, backdrop_grid=backdrop_grid)
    source = random_source(batch=1, views=2)
    encoding = model.encode_scene(source)
    rays = rays_of_view(source, view=1).slice(0, 50)
    full = model.render_rays(encoding, rays)
    bare = model.render_rays(encoding, rays, chunk_size=16, with_colour=False)  # chunks join without rgb too
    assert bare.rgb is None and bare.coarse.rgb is None
    for name in ("depth", "opacity", "slot_probs"):
        torch.testing.assert_close(getattr(bare, name), getattr(full, name))
        torch.testing.assert_close(getattr(bare.coarse, name), getattr(full.coarse, name))


@pytest.mark.parametrize("training", [False, True])
def test_the_appearance_decoder_renders_the_colour_and_the_decoder_the_rest(training):
    """With `separate_appearance`, rgb is what a model with the appearance decoder's weights as its
    decoder renders, and depth, opacity and slot probabilities are the decoder's own; in training
    both passes draw the same jitter and dropped rays."""

    def config(separate: bool):
        # stochastic depth draws from the global RNG, which the two passes share: off
        base = tiny_config(slot_drop_path=0.0, colour_blending=True, backdrop_grid=3, unseen_fill=True, separate_appearance=separate)
        return dataclasses.replace(base, decoder=dataclasses.replace(base.decoder, drop_path=0.0))

    torch.manual_seed(0)
    model = SlotLifter(config(True)).train(training)
    for parameter in model.appearance_decoder.parameters():
        parameter.data.normal_(0.0, 0.3)
    state = model.state_dict()
    plain, look = SlotLifter(config(False)).train(training), SlotLifter(config(False)).train(training)
    plain.load_state_dict({name: tensor for name, tensor in state.items() if not name.startswith("appearance_decoder.")})
    look.load_state_dict({name: tensor for name, tensor in state.items() if not name.startswith(("decoder.", "appearance_decoder."))}
                         | {name.removeprefix("appearance_"): tensor for name, tensor in state.items() if name.startswith("appearance_decoder.")})
    source = random_source(batch=1, views=2)
    rays = rays_of_view(source, view=1).slice(0, 40)
    both, partition, appearance = (
        network.render_rays(network.encode_scene(source), rays, lift_keep_ratio=0.5, generator=torch.Generator().manual_seed(3))
        for network in (model, plain, look)
    )
    torch.testing.assert_close(both.rgb, appearance.rgb)
    assert not torch.allclose(both.rgb, partition.rgb, atol=1e-3)
    for name in ("depth", "opacity", "slot_probs"):
        torch.testing.assert_close(getattr(both, name), getattr(partition, name))


def test_the_appearance_decoder_needs_a_single_pass_model():
    with pytest.raises(ValueError, match="separate_appearance"):
        tiny_config(num_fine_points=4, separate_appearance=True)
