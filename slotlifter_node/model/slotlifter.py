"""SlotLifter: encode a frame set into slots once, then render any rays from them.

    model = SlotLifter(preset.model)
    encoding = model.encode_scene(source, slot_noise=sigma)           # once per frame set
    output = model.render_rays(encoding, rays, chunk_size=4096)       # as many rays as needed

Annealed training quantities (slot noise, lift keep-ratio, locality box) are arguments,
computed by the caller from the training step; nothing here keeps a step counter.
"""

from __future__ import annotations

import dataclasses

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from slotlifter_node.geometry.rays import pixel_centres, pixel_rays
from slotlifter_node.model.config import ModelConfig
from slotlifter_node.model.decoder import BACKGROUND_SLOT, PointDecoder
from slotlifter_node.model.embeddings import PointEmbedding
from slotlifter_node.model.encoder import ResUNetEncoder, depth_input, encoder_input
from slotlifter_node.model.lifting import FeatureLifting, ViewSamples, sample_views
from slotlifter_node.model.measured_depth import (
    beyond_measured,
    mean_source_colour,
    measured_free_space,
    measured_occlusion,
    measured_surface_distance,
    mesh_crossing,
    searched_distances,
    unseen_by_sources,
)
from slotlifter_node.model.render import (
    backdrop_colour,
    background_slot_colour,
    beyond_far_weight,
    composite,
    compositing_weights,
)
from slotlifter_node.model.sampling import importance_samples, stratified_samples
from slotlifter_node.model.slot_attention import SlotAttention
from slotlifter_node.types import (
    LocalityBox,
    Rays,
    RenderOutput,
    SceneEncoding,
    SourceViews,
)


class SlotLifter(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.encoder = ResUNetEncoder(config.encoder)
        self.slot_attention = SlotAttention(config.slot_attention, config.feature_dim)
        self.empty_slot = nn.Parameter(torch.empty(1, 1, config.slot_dim))
        nn.init.xavier_uniform_(self.empty_slot)
        self.lifting = FeatureLifting(config.lifting, config.feature_dim)
        self.embedding = PointEmbedding(config.lifting.pe_frequencies, config.point_dim)
        self.decoder = PointDecoder(config.decoder, config.point_dim, config.slot_dim, config.feature_dim)
        # coarse-to-fine (ScanNet, DTU) uses a second decoder on the coarse + fine points
        self.fine_decoder = PointDecoder(config.decoder, config.point_dim, config.slot_dim, config.feature_dim) if config.num_fine_points else None
        # decoder.separate_appearance: the colour's own decoder, so the partition need not also render best
        self.appearance_decoder = PointDecoder(config.decoder, config.point_dim, config.slot_dim, config.feature_dim) if config.decoder.separate_appearance else None

    def encode_scene(self, source: SourceViews, *, slot_noise: float = 0.0, init_slots: Tensor | None = None) -> SceneEncoding:
        """Features and slots of a batch of frame sets.

        slot_noise: sigma of the slot-initialisation noise (0 at evaluation).
        init_slots: [B, K, S] replaces the learnable queries (temporal warm start); noise is not added.
        """
        _check_source(source, self.config)
        source = _with_padded_views_neutral(source)
        batch, views = source.batch_size, source.num_views
        pixels = encoder_input(source).flatten(0, 1)
        depth = depth_input(source).flatten(0, 1) if self.config.encoder.depth_input else None
        features, detail = self.encoder(pixels, depth)
        features = features.unflatten(0, (batch, views))  # [B, V, D_f, h, w]
        height, width = features.shape[-2:]
        tokens = features.permute(0, 1, 3, 4, 2).reshape(batch, views * height * width, -1)
        token_mask = source.view_mask[:, :, None].expand(-1, -1, height * width).reshape(batch, -1)
        if init_slots is None:
            initial = self.slot_attention.initial_slots(batch, slot_noise)
        else:
            _check_init_slots(init_slots, batch, self.config)
            initial = init_slots
        slots, attention = self.slot_attention(tokens, token_mask, initial)
        slots = torch.cat([self.empty_slot.expand(batch, -1, -1), slots], dim=1)
        attention = attention.reshape(batch, -1, views, height, width)
        detail = None if detail is None else detail.unflatten(0, (batch, views))  # [B, V, D_f, 2h, 2w]
        return SceneEncoding(slots=slots, features=features, attention=attention, source=source, detail=detail)

    def render_rays(
        self,
        encoding: SceneEncoding,
        rays: Rays,
        *,
        lift_keep_ratio: float = 1.0,
        background_box: LocalityBox | float | None = None,
        chunk_size: int | None = None,
        generator: torch.Generator | None = None,
        with_colour: bool = True,
    ) -> RenderOutput:
        """Volume-render rays [B, R] of the encoded scenes.

        lift_keep_ratio: fraction of rays that get lifted features (random-projection warm-up).
        background_box: the locality box (a float is a cube's half-extent, model units); None = constraint off.
        chunk_size: rays per chunk, to bound memory (None = all at once).
        generator: for the stratified jitter (training mode only) and the keep-ratio draw.
        with_colour: False skips the colour path (the colour MLP, colour blending): `rgb` is None
            and depth, opacity and slot probabilities are the same. Masks and clouds need no colour.
        With `decoder.separate_appearance`, `rgb` is the appearance decoder's render of the same
        points and everything else the decoder's.
        """
        if not 0.0 <= lift_keep_ratio <= 1.0:
            raise ValueError(f"render_rays: lift_keep_ratio must be in [0, 1], got {lift_keep_ratio}")
        if isinstance(background_box, (int, float)):
            background_box = LocalityBox(float(background_box))
        if self.appearance_decoder is None or not with_colour:
            return self._render(self.decoder, encoding, rays, lift_keep_ratio, background_box, chunk_size, generator, with_colour)
        # both passes must draw the same sample jitter and dropped rays: one generator, rewound
        if generator is None:
            generator = torch.Generator(device=rays.origins.device)
            generator.manual_seed(int(torch.randint(2**62, (1,))))
        settings, state = (lift_keep_ratio, background_box, chunk_size, generator), generator.get_state()
        partition = self._render(self.decoder, encoding, rays, *settings, with_colour=False)
        generator.set_state(state)
        appearance = self._render(self.appearance_decoder, encoding, rays, *settings, with_colour=True)
        return dataclasses.replace(partition, rgb=appearance.rgb)

    def _render(
        self, decoder: PointDecoder, encoding: SceneEncoding, rays: Rays, keep_ratio: float, box: LocalityBox | None,
        chunk_size: int | None, generator, with_colour: bool,
    ) -> RenderOutput:
        """`render_rays` with `decoder` (and the fine decoder, if any) in chunks of rays."""
        chunk = chunk_size or rays.num_rays
        # forked with or without colour, so the target rays draw the same jitter either way
        probe_generator = _forked(generator)
        probe = None
        if with_colour and self.config.decoder.backdrop_grid:
            probe = self._probe_colours(decoder, encoding, rays, box, chunk_size, probe_generator)
        outputs = [
            self._render_chunk(decoder, encoding, rays.slice(start, start + chunk), keep_ratio, box, generator, with_colour, probe)
            for start in range(0, rays.num_rays, chunk)
        ]
        return outputs[0] if len(outputs) == 1 else _concatenate(outputs)

    def with_points_per_ray(self, points_per_ray: int) -> SlotLifter:
        """The same network (shared weights, eval mode) sampling another number of points per ray.
        Nothing in the weights depends on the number of samples; only the sampler does."""
        sampling = dataclasses.replace(self.config.sampling, num_points=points_per_ray)
        twin = SlotLifter(dataclasses.replace(self.config, sampling=sampling))
        twin.load_state_dict(self.state_dict(), assign=True)
        return twin.eval()

    @torch.no_grad()
    def _probe_colours(self, decoder: PointDecoder, encoding: SceneEncoding, rays: Rays, box: LocalityBox | None, chunk_size: int | None, generator) -> Tensor:
        """[B, 4] `render.backdrop_colour` (RGBA) of a grid of each source view's rays, rendered by `decoder` without
        colour between the target rays' first near and far bounds (gradient-free: a probe of the geometry),
        and with `decoder.unseen_fill` [B, 8]: `render.background_slot_colour` of the same rays after it."""
        source, grid = encoding.source, self.config.decoder.backdrop_grid
        height, width = source.image_size
        scale = torch.tensor([width / grid, height / grid], device=source.images.device, dtype=source.intrinsics.dtype)
        origins, directions = pixel_rays(source.intrinsics, source.cam_to_world, pixel_centres(grid, grid, scale.device, scale.dtype) * scale)
        batch, count = source.batch_size, source.num_views * grid * grid
        near, far = rays.near[:, :1].expand(batch, count), rays.far[:, :1].expand(batch, count)
        probe = Rays(origins.reshape(batch, count, 3), directions.reshape(batch, count, 3), near, far)
        rendered = self._render(decoder, encoding, probe, 1.0, box, chunk_size, generator, with_colour=False)
        # bilinear at the grid's pixel centres, the probe rays' own pixels
        colours = F.interpolate(source.images.flatten(0, 1), size=(grid, grid), mode="bilinear", align_corners=False)
        colours = colours.unflatten(0, (batch, source.num_views)).permute(0, 1, 3, 4, 2).reshape(batch, count, 3)
        valid = source.view_mask[:, :, None].expand(-1, -1, grid * grid).reshape(batch, count)
        depth, far = rendered.depth.to(colours.dtype), far.to(colours.dtype)
        backdrop = backdrop_colour(depth, far, colours, valid)
        if not self.config.decoder.unseen_fill:
            return backdrop
        return torch.cat([backdrop, background_slot_colour(depth, far, rendered.slot_probs[..., 0].to(colours.dtype), colours, valid)], dim=-1)

    def _render_chunk(
        self,
        decoder: PointDecoder,
        encoding: SceneEncoding,
        rays: Rays,
        keep_ratio: float,
        box: LocalityBox | None,
        generator,
        with_colour: bool,
        probe: Tensor | None = None,
    ) -> RenderOutput:
        """probe [B, 4 or 8]: `_probe_colours`' RGBA, the backdrop composited behind and near the far end
        of every ray, then the unseen points' fill if there is one (None = off)."""
        keep = None
        if keep_ratio < 1.0:
            draw = torch.rand(rays.origins.shape[:2], device=rays.origins.device, generator=generator)
            keep = draw < keep_ratio  # [B, R]
        t = stratified_samples(rays.near, rays.far, self.config.num_points, jitter=self.training, generator=generator)
        coarse, weights = self._decode(decoder, encoding, rays, t, keep, box, with_colour, probe)
        if self.fine_decoder is None:
            return self._with_measured_colour(decoder, encoding, rays, t, coarse, keep, box, probe)
        t_all = importance_samples(t, weights, rays.near, rays.far, self.config.num_fine_points, self.training, generator)
        fine, _ = self._decode(self.fine_decoder, encoding, rays, t_all, keep, box, with_colour, probe)
        return dataclasses.replace(self._with_measured_colour(self.fine_decoder, encoding, rays, t_all, fine, keep, box, probe), coarse=coarse)

    def _with_measured_colour(
        self, decoder: PointDecoder, encoding: SceneEncoding, rays: Rays, t: Tensor, rendered: RenderOutput,
        keep: Tensor | None, box: LocalityBox | None, probe: Tensor | None,
    ) -> RenderOutput:
        """`rendered` (from samples t [B, R, P]) recoloured, in evaluation, by what the source views' measured
        depth says about each ray: where `decoder.surface_colour` is on and it puts a surface near the
        rendered depth (`_measured_surface`), the decoder's colour of a point moved
        there, mixed by `decoder.surface_source_mean` with the source pixels that see it (weighed by
        `decoder.surface_source_view_weighting`); where
        `decoder.backdrop_beyond_measured` is on, it puts none there and the rendered surface lies outside the
        measured box (`beyond_measured`), the backdrop probe's colour (probe [B, 4 or 8]) as far as its alpha
        goes; where `decoder.unseen_surface_fill` is on, it puts none there either and no source view sees the rendered
        surface (`unseen_by_sources`), the unseen fill's colour (probe [B, 8]) as far as its alpha goes. Depth, opacity
        and slot probabilities are unchanged."""
        settings = self.config.decoder
        backdrop_margin = settings.backdrop_beyond_measured if probe is not None else None
        if (not settings.surface_colour and backdrop_margin is None and not settings.unseen_surface_fill) or self.training or rendered.rgb is None or encoding.source.depth is None:
            return rendered
        search = settings.surface_search
        distance, found = self._measured_surface(rays, rendered, encoding.source)
        rgb = rendered.rgb
        if settings.surface_colour:
            nearest = (t - distance[..., None]).abs().argmin(dim=-1, keepdim=True)  # [B, R, 1]
            moved = t.scatter(-1, nearest, distance[..., None])  # ordered still: the nearest sample moved
            at_surface, _ = self._decode(decoder, encoding, rays, moved, keep, box, True, probe, only_sample=nearest[..., 0])
            rgb = torch.where(found[..., None], at_surface.rgb, rgb)
        if settings.surface_source_mean is not None:
            points = rays.origins + rays.directions * distance[..., None]  # [B, R, 3]
            mean, seen = mean_source_colour(points, encoding.source, search.agreement, search.depth_edge, rays.directions, settings.surface_source_view_weighting)
            rgb = torch.where((found & seen)[..., None], torch.lerp(rgb, mean.to(rgb.dtype), settings.surface_source_mean), rgb)
        surface = rays.origins + rays.directions * rendered.depth[..., None]  # [B, R, 3]
        past = torch.zeros_like(found)
        if backdrop_margin is not None:
            past = ~found & beyond_measured(surface, encoding.source, backdrop_margin)
            rgb = torch.lerp(rgb, probe[:, None, :3].to(rgb.dtype), (past[..., None] * probe[:, None, 3:4]).to(rgb.dtype))
        if settings.unseen_surface_fill and probe is not None:
            unseen = ~found & ~past & unseen_by_sources(surface, encoding.source, settings.occlusion_margin)
            # as unseen_fill's: near the far bound a ray shows the backdrop, not the table
            share = unseen * (1.0 - beyond_far_weight(rendered.depth, rays.far)) * probe[:, None, 7]
            rgb = torch.lerp(rgb, probe[:, None, 4:7].to(rgb.dtype), share[..., None].to(rgb.dtype))
        return dataclasses.replace(rendered, rgb=rgb)

    def _measured_surface(self, rays: Rays, rendered: RenderOutput, source: SourceViews) -> tuple[Tensor, Tensor]:
        """Where the measured surface lies along each ray for the colour (`decoder.surface_search`, best match, from
        the rendered depth; on the rays rendered as background, `decoder.background_free_space_neighbourhood`'s search
        where it finds one; the nearest depth-mesh crossing over both where `surface_search.mesh_span` is set):
        distance [B, R] and found [B, R]."""
        settings = self.config.decoder
        search = dataclasses.replace(settings.surface_search, mesh_span=None)  # the crossing once, below, for both searches
        distance, found = measured_surface_distance(rays.origins, rays.directions, rendered.depth, source, search, best_match=True)
        if settings.background_free_space_neighbourhood is not None:
            on_table, found_there = measured_surface_distance(rays.origins, rays.directions, rendered.depth, source,
                                                              dataclasses.replace(search, free_space_neighbourhood=settings.background_free_space_neighbourhood), best_match=True)
            use = found_there & (rendered.slot_probs[..., BACKGROUND_SLOT - 1] > 0.5)  # slot_probs leave the empty slot out
            distance, found = torch.where(use, on_table, distance), found | use
        if settings.surface_search.mesh_span is not None:
            crossing, crossed = mesh_crossing(rays.origins, rays.directions, searched_distances(rendered.depth, search), source, settings.surface_search.mesh_span)
            distance, found = torch.where(crossed, crossing, distance), found | crossed
        return distance, found

    def _decode(
        self,
        decoder: PointDecoder,
        encoding: SceneEncoding,
        rays: Rays,
        t: Tensor,
        keep: Tensor | None,
        box: LocalityBox | None,
        with_colour: bool,
        probe: Tensor | None,
        only_sample: Tensor | None = None,
    ) -> tuple[RenderOutput, Tensor]:
        """Points at distances t [B, R, P] -> the rendered rays and their compositing weights [B, R, P].
        only_sample [B, R]: render each ray's point of this index alone, at full weight (None: volume rendering)."""
        batch, num_rays, points_per_ray = t.shape
        points = rays.origins[:, :, None] + t[..., None] * rays.directions[:, :, None]  # [B, R, P, 3]
        flat_points = points.reshape(batch, -1, 3)
        directions = rays.directions[:, :, None].expand_as(points).reshape(batch, -1, 3)
        point_keep = None if keep is None else keep[:, :, None].expand(-1, -1, points_per_ray).reshape(batch, -1)
        blending = with_colour and decoder.colour_blending is not None  # the one reader of the views' cosines
        samples = sample_views(flat_points, encoding.source, encoding.features, encoding.detail, directions=directions if blending else None)
        lifted = self.lifting(self._lifting_views(samples, flat_points, encoding.source), point_keep)
        embedding = self.embedding(flat_points, directions)
        outside = None if box is None else box.outside(flat_points)
        kept = self._measured_visibility(_kept(samples, point_keep), flat_points, encoding.source)
        decoded = decoder(lifted, embedding, encoding.slots, points_per_ray, outside, kept, with_colour=with_colour)
        density = decoded.density.reshape(batch, num_rays, points_per_ray)
        carving = self.config.decoder.free_space_margin
        if carving is not None and encoding.source.depth is not None:
            density = density.masked_fill(measured_free_space(flat_points, encoding.source, carving).reshape(density.shape), 0.0)
        weights = compositing_weights(density, t, rays.near, rays.far, self.config.sampling.spacing_scale)
        if only_sample is not None:
            weights = F.one_hot(only_sample, points_per_ray).to(weights.dtype)
        per_ray = None if probe is None else _kept_probe(probe, keep, num_rays)
        unseen_fill = None
        if per_ray is not None and self.config.decoder.unseen_fill:
            seen = kept.visible.any(dim=1).reshape(batch, num_rays, points_per_ray)
            unseen_fill = (per_ray[..., 4:], ~seen)
        output = composite(
            weights,
            None if decoded.colour is None else decoded.colour.reshape(batch, num_rays, points_per_ray, 3),
            decoded.slot_weights.reshape(batch, num_rays, points_per_ray, -1),
            t,
            rays.far,
            None if per_ray is None else per_ray[..., :4],
            unseen_fill,
        )
        return output, weights

    def _measured_visibility(self, samples: ViewSamples, points: Tensor, source: SourceViews) -> ViewSamples:
        """samples at points [B, N, 3] with the views that measured an occluder in front of a point
        made invisible to it (`decoder.occlusion_margin`; unchanged when off or without depth)."""
        margin = self.config.decoder.occlusion_margin
        if margin is None or source.depth is None:
            return samples
        return dataclasses.replace(samples, visible=_unoccluded(samples, points, source, margin))

    def _lifting_views(self, samples: ViewSamples, points: Tensor, source: SourceViews) -> ViewSamples:
        """samples at points [B, N, 3] with the views that measured an occluder in front of a point left out of its
        lifted feature (`lifting.occlusion_margin`), but for the points every view has hidden, which keep them all
        rather than lift nothing (unchanged when off or without depth)."""
        margin = self.config.lifting.occlusion_margin
        if margin is None or source.depth is None:
            return samples
        unoccluded = _unoccluded(samples, points, source, margin)  # [B, V, N]
        seen = unoccluded.any(dim=1, keepdim=True)
        return dataclasses.replace(samples, visible=torch.where(seen, unoccluded, samples.visible))


def _unoccluded(samples: ViewSamples, points: Tensor, source: SourceViews, margin: float) -> Tensor:
    """[B, V, N] bool: view v has point n in its image and measured no surface more than `margin` nearer than it."""
    return samples.visible & ~measured_occlusion(points, source, margin)


def _forked(generator: torch.Generator | None) -> torch.Generator | None:
    """A new generator seeded by one draw of `generator` (None for None)."""
    if generator is None:
        return None
    return torch.Generator(device=generator.device).manual_seed(int(torch.randint(2**62, (1,), generator=generator, device=generator.device)))


def _kept(samples: ViewSamples, keep: Tensor | None) -> ViewSamples:
    """The samples with every view invisible at points [B, N] whose lifted feature was dropped:
    a ray without lifted features must not get the source views' colours another way."""
    if keep is None:
        return samples
    return dataclasses.replace(samples, visible=samples.visible & keep[:, None])


def _kept_probe(probe: Tensor, keep: Tensor | None, num_rays: int) -> Tensor:
    """probe [B, C] RGBA colours -> [B, R, C] for each ray, transparent where keep [B, R] drops the lifted
    features (as `_kept`: such a ray reads nothing from the source images)."""
    per_ray = probe[:, None].expand(-1, num_rays, -1)
    return per_ray if keep is None else per_ray * keep[..., None].to(per_ray.dtype)


def _concatenate(outputs: list[RenderOutput]) -> RenderOutput:
    """Chunks along the ray axis -> one RenderOutput."""
    coarse = None if outputs[0].coarse is None else _concatenate([output.coarse for output in outputs])
    joined = {
        field.name: None if getattr(outputs[0], field.name) is None else torch.cat([getattr(output, field.name) for output in outputs], dim=1)
        for field in dataclasses.fields(RenderOutput)
        if field.name != "coarse"
    }
    return RenderOutput(**joined, coarse=coarse)


def _with_padded_views_neutral(source: SourceViews) -> SourceViews:
    """Padded views may carry any numbers (zeros, NaN); give them an identity camera and black
    image so no NaN or singular matrix reaches the maths. `view_mask` keeps them ignored."""
    absent = ~source.view_mask
    if not absent.any():
        return source
    eye3 = torch.eye(3, dtype=source.intrinsics.dtype, device=source.intrinsics.device)
    eye4 = torch.eye(4, dtype=source.cam_to_world.dtype, device=source.cam_to_world.device)
    return SourceViews(
        images=torch.where(absent[..., None, None, None], torch.zeros_like(source.images), source.images),
        intrinsics=torch.where(absent[..., None, None], eye3, source.intrinsics),
        cam_to_world=torch.where(absent[..., None, None], eye4, source.cam_to_world),
        view_mask=source.view_mask,
        depth=None if source.depth is None else torch.where(absent[..., None, None], torch.nan, source.depth),
    )


def _check_source(source: SourceViews, config: ModelConfig) -> None:
    batch, views = source.batch_size, source.num_views
    expected = {
        "images": (batch, views, 3) + tuple(source.image_size),
        "intrinsics": (batch, views, 3, 3),
        "cam_to_world": (batch, views, 4, 4),
        "view_mask": (batch, views),
    }
    if source.depth is not None:
        expected["depth"] = (batch, views) + tuple(source.image_size)
    for name, shape in expected.items():
        actual = tuple(getattr(source, name).shape)
        if actual != shape:
            raise ValueError(f"SourceViews.{name}: expected shape {shape}, got {actual}")
    if source.view_mask.dtype != torch.bool:
        raise ValueError(f"SourceViews.view_mask must be bool, got {source.view_mask.dtype}")
    if not source.view_mask.any(dim=1).all():
        raise ValueError("SourceViews.view_mask: every scene needs at least one real view")
    if config.lifting.view_aggregation == "single" and views != 1:
        raise ValueError(f"SourceViews: this model lifts from a single view (view_aggregation 'single'), got {views} views")


def _check_init_slots(init_slots: Tensor, batch: int, config: ModelConfig) -> None:
    expected = (batch, config.num_slots, config.slot_dim)
    if tuple(init_slots.shape) != expected:
        raise ValueError(f"encode_scene init_slots: expected shape {expected} (B, K, S), got {tuple(init_slots.shape)}")
