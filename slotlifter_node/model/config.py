"""The SlotLifter model's configuration: one frozen dataclass per stage, one `ModelConfig` over them.

Only image-independent architecture numbers live here. Image size, number of source views,
near/far and every training-schedule number belong to `slotlifter_node.config` (DataConfig,
TrainConfig); the per-dataset values of all three are the presets in `model.presets`.
Each stage's constructor takes its own sub-config (plus the widths of its inputs).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from slotlifter_node.config_checks import require_positive


@dataclass(frozen=True)
class EncoderConfig:
    """9-channel ResNet-34-trunk U-Net (spec section 1)."""

    feature_dim: int = 64
    """D_f: width of the output feature map (1/4 of the input resolution)."""
    stem_width: int = 64
    """Channels of the 7x7 stride-2 stem."""
    stage_widths: tuple[int, int, int] = (64, 128, 256)
    """Channels of the three stride-2 basic-block stages (ResNet-34's layer1..layer3)."""
    stage_blocks: tuple[int, int, int] = (3, 4, 6)
    """Basic blocks per stage (ResNet-34's 3, 4, 6; its fourth stage is dropped)."""
    input_skip: bool = False
    """Add a 1x1 projection of the 9-channel input (average-pooled to the feature grid) to the
    output. Instance norm removes each image's mean colour and its constant camera-centre channels,
    so the background slot comes out the same whatever the table's colour (not in the paper)."""
    depth_input: bool = False
    """Also read each pixel's measured surface point (from `SourceViews.depth`) and a has-depth
    flag, through a zero-initialised stem branch: slot attention then sees geometry an RGB-D rig
    measures instead of inferring it from one view's colours. Views without depth get zeros
    (not in the paper)."""
    detail_map: bool = False
    """Also output a detail map at 1/2 of the input resolution (from the stem's output and the
    up-sampled feature map, through a zero-initialised last conv) that lifting adds to what points
    read from the 1/4 map: objects a few pixels wide have most of their pixels on a boundary, which
    a 1/4 map blurs (not in the paper). Slot attention still reads the 1/4 map."""

    def __post_init__(self) -> None:
        require_positive(self, "feature_dim", "stem_width")
        if len(self.stage_widths) != 3 or len(self.stage_blocks) != 3:
            raise ValueError("EncoderConfig: stage_widths and stage_blocks need exactly 3 entries each")
        if min(self.stage_widths) <= 0 or min(self.stage_blocks) <= 0:
            raise ValueError(f"EncoderConfig: stage widths/blocks must be positive, got {self.stage_widths} / {self.stage_blocks}")


@dataclass(frozen=True)
class SlotAttentionConfig:
    """Slot attention with learnable queries and the BO-QSA gradient path (spec section 1)."""

    num_slots: int = 8
    """K: object slots including the background slot; the learned empty slot is extra."""
    slot_dim: int = 256
    """S: slot width."""
    iterations: int = 3
    """Attention iterations; only the last one carries gradient (BO-QSA). It adds no parameters, so a
    trained file can run more than it trained with; for the shipped file (3) that parted some merged
    objects and merged others: val-10 FG-ARI rose with 7, the first 17 test scenes fell
    (models/slotlifter-tabletop.md, session 33)."""
    mlp_ratio: int = 4
    """Hidden width of the residual slot MLP, in multiples of S."""
    drop_path: float = 0.2
    """Probability of dropping the residual MLP branch per scene during training."""
    normalisation_offset: float = 1.0
    """Added to the per-slot attention sum before the weighted mean (the reference uses 1, not 1e-8)."""

    def __post_init__(self) -> None:
        require_positive(self, "num_slots", "slot_dim", "iterations", "mlp_ratio", "normalisation_offset")
        _check_probability(self, "drop_path")


@dataclass(frozen=True)
class LiftingConfig:
    """Slot-guided feature lifting and the positional embedding (spec section 2)."""

    point_dim: int = 64
    """D: point-feature width of lifting, embedding and decoder."""
    view_aggregation: Literal["single", "mean_var"] = "single"
    """'single': one source view, Linear(rgb+feat) masked by visibility; 'mean_var':
    visibility-weighted mean and variance over any number of views, then Linear."""
    pe_frequencies: int = 10
    """Sin/cos frequencies 2^0..2^(n-1) per coordinate for point and direction."""
    occlusion_margin: float | None = None
    """Not in the paper, which has RGB only. A point's lifted feature leaves out the source views that measured a
    surface more than this (model units of z-depth) nearer than the point around its projection
    (`measured_depth.measured_occlusion`): where two objects touch, such a view's pixels there show the other
    object. A point every view has hidden keeps the views that have it in their images. Needs depth in
    `SourceViews`. None: every view that has the point in its image. Trained with stage 10's recipe it held the
    table better and split the objects worse (model card, session 57)."""

    def __post_init__(self) -> None:
        require_positive(self, "point_dim", "pe_frequencies")
        if self.occlusion_margin is not None:
            require_positive(self, "occlusion_margin")
        if self.view_aggregation not in ("single", "mean_var"):
            raise ValueError(f"LiftingConfig.view_aggregation must be 'single' or 'mean_var', got {self.view_aggregation!r}")


@dataclass(frozen=True)
class SurfaceSearch:
    """How `measured_depth.measured_surface_distance` looks for the measured surface along a ray (model units).
    Chosen on val scenes 10-39 (64 samples per ray, the session 33 file, `tools/refinement_sweep.py`,
    session 34 of the model card), scored by the NV-FG-ARI of the masks carried over to it."""

    window: float = 0.8
    """Along the ray either side of the rendered distance searched (0.4: NV-FG-ARI 0.839, against 0.841)."""
    tolerance: float = 0.015
    """Of z-depth: a point lies on a view's measured surface within this of it (0.01 / 0.02: NV-FG-ARI
    0.829 / 0.839, NV-ARI 0.851 / 0.836, against 0.842 here)."""
    step: float = 0.01
    """Between the points searched along the ray (below the tolerance, so that no surface falls
    between two of them)."""
    free_space_margin: float = 0.05
    """A point some view measured more than this in front of its surface is empty
    (`measured_depth.measured_free_space`, the decoder's test; 0.1: NV-FG-ARI 0.838)."""
    free_space_neighbourhood: int = 3
    """The pixels around a projection whose nearest measured surface that test takes (`measured_depth.measured_free_space`):
    3, each pixel's 3x3 neighbourhood read bilinearly (the decoder's); 2, the 2x2 pixels a bilinear read takes, which carves
    the halo the 3x3 test leaves beside an object's silhouette (found there, the table behind takes the object's colour;
    on the tabletop file, val scenes 40-49 PSNR +0.133 dB: the table some source sees +0.43, the objects -0.43; session 56)."""
    agreement: float = 0.067
    """Of z-depth: a source pixel sees the found point when its measured depth lies within this of it
    (`measured_depth.mean_source_colour`; about tools/psnr_ceiling.py's 2 % at 1 m; 0.03: val scenes 40-59 PSNR the same
    within 0.001 dB at share 0.3, models/slotlifter-tabletop.run/session41/mean-colour-val40-59.txt)."""
    depth_edge: float | None = None
    """`measured_depth.measured_mismatch`'s: where a view's depth spans more than this around a projection, read
    its nearest pixel, not a blend across the silhouette (None: bilinear everywhere; with refine, 0.1 on the tabletop
    file: val scenes 40-49 PSNR +0.11 dB, models/slotlifter-tabletop.run/session42/refine-edge-val40-49.txt)."""
    mesh_span: float | None = None
    """Where a ray passes through a source view's measured depth taken as a surface (`measured_depth.mesh_crossing`: a
    bilinear patch on each 2x2 quad of pixels whose depths lie within a factor 1 + this of each other, none across a
    silhouette), take the nearest such crossing among the points searched instead (None: off). On the tabletop file,
    0.03, crossings counted from either side of a patch (session 60): val scenes 40-49 PSNR +0.40 dB, 50-59 +0.50, test
    +0.35 (from in front only, session 59: +0.20, +0.35, +0.27; on 40-49 the seen table +0.9, the objects -0.8, each
    object's mesh stopping half a pixel inside its silhouette); 0.01 / 0.05 / 0.1 on 40-49, from in front only: -0.73 /
    +0.24 / -0.20, a slanted surface's quads fail a tight span, the foot of an object against the table passes a loose
    one (models/slotlifter-tabletop.md, sessions 59-60)."""
    refine: bool = False
    """Move the found point between its neighbours on the ray to where the mismatch, V-shaped about the surface,
    would be zero (`measured_depth._refined_offset`): the search's step alone leaves it up to half a step off
    (alone, on the tabletop file: val scenes 40-49 PSNR +0.014 dB)."""

    def __post_init__(self) -> None:
        for name in ("window", "tolerance", "step", "free_space_margin", "agreement", "depth_edge", "mesh_span"):
            if getattr(self, name) is not None and not getattr(self, name) > 0:
                raise ValueError(f"SurfaceSearch.{name} must be positive, got {getattr(self, name)}")
        if self.free_space_neighbourhood not in (2, 3):
            raise ValueError(f"SurfaceSearch.free_space_neighbourhood must be 2 or 3 (pixels), got {self.free_space_neighbourhood!r}")


@dataclass(frozen=True)
class DecoderConfig:
    """Allocation transformer, point-slot mapping, slot density and colour MLP (spec section 3)."""

    num_blocks: int = 4
    """Allocation-transformer blocks."""
    num_heads: int = 4
    """Heads of both the cross-attention and the ray self-attention."""
    ffn_ratio: int = 4
    """FFN hidden width in multiples of D."""
    self_attention_width_ratio: int = 4
    """The ray self-attention projects D to D / this (the reference's narrow self-attention)."""
    drop_path: float = 0.2
    """Stochastic depth of the last block; it rises linearly from 0 at the first."""
    colour_hidden: int = 64
    """Width of the colour MLP's hidden layers."""
    colour_layers: int = 4
    """Hidden layers of the colour MLP."""
    lifted_colour: bool = False
    """Also feed the colour MLP a projection of the point's lifted feature (the source views' RGB
    and features there). The paper's colour comes from the slots alone, which cannot render
    texture; this lets it through (+4 dB PSNR on tabletop) but weakens the point-slot mapping
    that the masks come from (NV-FG-ARI 0.62 -> 0.45, models/slotlifter-tabletop.md). Not in the paper."""
    colour_blending: bool = False
    """Blend the colours the source views show at each point into its colour (`ColourBlending`),
    with per-view weights the decoder learns: val PSNR 19.3 -> 25.3 dB on tabletop, trained with
    the partition frozen (models/slotlifter-tabletop.md, session 14). Not in the paper (IBRNet's idea)."""
    colour_blend_hidden: int = 32
    """Hidden width of the blending's per-view scoring MLP."""
    density_correction: int = 0
    """Hidden width of a density correction, 0 = off: a small MLP on each point's decoded feature
    whose output multiplies the slot density by exp(output) (`DensityCorrection`, zero at init,
    so trained weights render the same until it trains). The slot density is read from the same
    logits as the point-slot mapping, so geometry cannot be trained without moving the partition;
    this path can. Trained on tabletop it cut the rendered depth's error by a fifth, on the table
    only, for -0.13 dB val PSNR (models/slotlifter-tabletop.md, session 19). Not in the paper."""
    backdrop_grid: int = 0
    """Render the backdrop, 0 = off: what the source views show beyond the far bound (the room past
    the table), found by rendering a backdrop_grid x backdrop_grid grid of each source view's rays
    without colour (`render.backdrop_colour`), then composited behind every ray and taken by its
    points near far (`render.composite`). A novel ray that misses the table has no source view
    seeing any point along it, so neither blending nor lifting can colour it. No parameters: it
    works on any trained weights (val PSNR 25.3 -> 26.3 dB on tabletop, models/slotlifter-tabletop.md,
    session 15). Not in the paper."""

    unseen_fill: bool = False
    """Paint the background slot's points that no source view sees (table outside every source
    camera's view) in the colour the source views show on the background slot, found by the
    backdrop's probe (so it needs backdrop_grid). The colour MLP has no lifted feature there and
    renders one grey for every table; it fades out near the far bound, where the backdrop's colour
    takes over. No parameters: on the tabletop weights test PSNR 25.90 -> 26.13 dB, val 26.86 ->
    27.32 (models/slotlifter-tabletop.md, session 20; on in the shipped file). Off in every preset.
    Not in the paper."""

    free_space_margin: float | None = None
    """Carve the density with the source views' measured depth, None = off: a point that some
    source view sees more than this far (model units of z-depth) in front of the surface it measured
    there renders nothing (`measured_depth.measured_free_space`). Needs depth in `SourceViews`;
    without it, or where a view measured nothing, nothing is carved. No parameters. Not in the paper."""
    occlusion_margin: float | None = None
    """Colour blending and the unseen fill count a source view as seeing a point only if it measured
    no surface more than this far (model units of z-depth) in front of it, None = off: else its
    pixel there may show the occluder (`measured_depth.measured_occlusion`). Needs depth in
    `SourceViews`; lifting, density and slots are unchanged. No parameters. Not in the paper."""

    surface_colour: bool = False
    """In evaluation, render each ray's colour at the surface the source views' measured depth puts
    near its rendered depth (`measured_depth.measured_surface_distance`, best match), as the colour of
    that one point, instead of blending the colours of every point along the ray by its weight;
    rays with no measured surface nearby render as before. Volume rendering spreads a surface's weight
    over points in front of and behind it, and each of them reads the source images at a different
    place: the texture blurs. Needs depth in `SourceViews` (off without it); depth, opacity and slot
    probabilities are unchanged. No parameters. On the tabletop file: val-10 PSNR 27.36 -> 28.25 dB,
    test-100 26.62 -> 27.11 (models/slotlifter-tabletop.md, session 39). Not in the paper."""

    backdrop_beyond_measured: float | None = None
    """In evaluation, a ray with no measured surface near its rendered depth (the search of `surface_colour`)
    whose rendered surface lies more than this (model units) outside the box of every point the source
    views measured renders the backdrop's colour (`measured_depth.beyond_measured`; as far as the probe's
    alpha goes), None = off. No source view measured anything there, so what the
    field renders there is a guess past its data; the views show the backdrop past the table instead.
    Needs depth in `SourceViews` and `backdrop_grid`; depth, opacity and slot probabilities are
    unchanged. No parameters. On the tabletop file (with surface_colour), margin 0.05: val scenes 40-59
    PSNR 28.91 -> 29.37 dB, 60-99 27.52 -> 27.73 (models/slotlifter-tabletop.md, session 40). Not in the paper."""

    unseen_surface_fill: bool = False
    """In evaluation, a ray with no measured surface near its rendered depth (the search of `surface_colour`),
    not painted by `backdrop_beyond_measured`, whose rendered surface no source view sees
    (`measured_depth.unseen_by_sources`, with `occlusion_margin`'s margin) renders the unseen fill's colour (the
    source views' colour of the background slot) as far as its alpha goes, fading out near the far bound.
    `unseen_fill` paints such points only by their background-slot weight, visibility and distance to the far
    bound: on the tabletop file the table no source sees still rendered darker than the table. Needs
    depth in `SourceViews`, `unseen_fill` and `occlusion_margin`; depth, opacity and slot probabilities are
    unchanged. No parameters. On the tabletop file: val scenes 60-69 PSNR 27.44 -> 27.56 dB, test-100
    27.76 -> 28.02 (models/slotlifter-tabletop.md, session 43). Not in the paper."""

    surface_source_mean: float | None = None
    """With `surface_colour`, in evaluation, this share of the colour of a ray whose measured surface the
    search found is the plain mean of the source pixels that see that point (their measured depth within
    `SurfaceSearch.agreement` of its z-depth; `measured_depth.mean_source_colour`), the rest the
    decoder's colour there, None = off. The two err apart (the mean alone: val scenes 40-59 PSNR -0.56 dB), so
    the mix gains. No parameters. On the tabletop file, share 0.3: val scenes 40-59 PSNR 29.37 -> 29.50 dB,
    60-99 27.73 -> 27.82 (models/slotlifter-tabletop.md, session 41). Not in the paper."""
    surface_source_view_weighting: float = 0.0
    """k >= 0: `surface_source_mean`'s mean weighs each source pixel by exp(k (c - c_best)), c the cosine between the
    rendered ray and that view's ray to the point, c_best the largest among the views that see it; 0 = the plain mean.
    Highlights move with the camera: the view that looks along the rendered ray shows the nearest to what it sees.
    No parameters. On the tabletop file, k 2 with the share at 0.5: val scenes 40-59 PSNR +0.059 dB, 60-79 +0.083 (the
    share at 0.5 alone: -0.008 on 60-79; models/slotlifter-tabletop.md, session 58). Not in the paper."""
    surface_search: SurfaceSearch = field(default_factory=SurfaceSearch)
    """How `surface_colour`, `surface_source_mean` and `backdrop_beyond_measured` look for the measured surface
    along a ray (the default: the masks' search, chosen for them). No parameters. On the tabletop file, tolerance
    0.003, step 0.0025, depth_edge 0.1 and refine: val scenes 40-59 PSNR 29.50 -> 29.83 dB (models/slotlifter-tabletop.md,
    session 42); tolerances that fine need depth as exact as the simulator's, a real sensor's its noise."""
    background_free_space_neighbourhood: int | None = None
    """On the rays the model renders as the background slot (its probability over a half), the surface those options
    read is that of `surface_search` run again with this `SurfaceSearch.free_space_neighbourhood` (2), where it finds
    one; None = off. The 3x3 test leaves a halo beside each object's silhouette uncarved, where a ray passing the object
    finds it and the table behind takes the object's colour; the 2x2 test carves the halo and an object's own rim too,
    so it serves only the rays the model sees as the table. No parameters. On the tabletop file: val scenes 40-49 PSNR
    +0.133 dB, 50-59 +0.059 (2x2 on every ray: +0.133 / +0.026, the objects -0.4; models/slotlifter-tabletop.md,
    session 56). Not in the paper."""

    density_activation: Literal["relu", "softplus"] = "relu"
    """What turns a point's slot logits into density (Eq. 4): the paper's ReLU, or softplus. Once every
    logit of every training point is negative a ReLU renders nothing and passes no gradient back, and
    the run cannot recover (a tabletop first stage did so at step 175 with seed 0,
    models/slotlifter-tabletop.md, session 48); softplus is never zero. Not in the paper."""

    separate_appearance: bool = False
    """A second decoder of the same shape, with weights of its own, renders the colour (its own
    density, slot mixture and colour, backdrop probe included); this one then renders only depth,
    opacity and slot probabilities. Each point's density and colour are read from its slot
    mixture, so the partition that segments best and the one that renders best pull apart
    (self-training on tabletop: FG-ARI +0.04, PSNR -0.45 dB; models/slotlifter-tabletop.md,
    session 18); with two decoders each keeps its own. Both read the same slots and lifted
    features. Not in the paper."""

    def __post_init__(self) -> None:
        require_positive(self, "num_blocks", "num_heads", "ffn_ratio", "self_attention_width_ratio", "colour_hidden", "colour_layers", "colour_blend_hidden")
        _check_probability(self, "drop_path")
        for name in ("backdrop_grid", "density_correction"):
            if getattr(self, name) < 0:
                raise ValueError(f"DecoderConfig.{name} must be >= 0 (0 = off), got {getattr(self, name)}")
        for name in ("free_space_margin", "occlusion_margin", "backdrop_beyond_measured"):
            if getattr(self, name) is not None and getattr(self, name) < 0:
                raise ValueError(f"DecoderConfig.{name} must be >= 0 (None = off), got {getattr(self, name)}")
        if self.background_free_space_neighbourhood is not None:
            SurfaceSearch(free_space_neighbourhood=self.background_free_space_neighbourhood)  # the same check, the same message
        if self.unseen_fill and not self.backdrop_grid:
            raise ValueError("DecoderConfig.unseen_fill reads the backdrop's probe: set backdrop_grid > 0 too")
        if self.unseen_surface_fill and not (self.unseen_fill and self.occlusion_margin is not None):
            raise ValueError("DecoderConfig.unseen_surface_fill paints unseen_fill's colour where occlusion_margin says no view sees: set both")
        if self.backdrop_beyond_measured is not None and not self.backdrop_grid:
            raise ValueError("DecoderConfig.backdrop_beyond_measured paints the backdrop's probe colour: set backdrop_grid > 0 too")
        if self.density_activation not in ("relu", "softplus"):
            raise ValueError(f"DecoderConfig.density_activation must be 'relu' or 'softplus', got {self.density_activation!r}")
        if self.surface_source_mean is not None:
            if not 0.0 < self.surface_source_mean <= 1.0:
                raise ValueError(f"DecoderConfig.surface_source_mean is a share in (0, 1] (None = off), got {self.surface_source_mean!r}")
            if not self.surface_colour:
                raise ValueError("DecoderConfig.surface_source_mean mixes colour at the surface surface_colour finds: set surface_colour too")
        if not self.surface_source_view_weighting >= 0.0:
            raise ValueError(f"DecoderConfig.surface_source_view_weighting is a sharpness >= 0 (0 = the plain mean), got {self.surface_source_view_weighting!r}")
        if self.surface_source_view_weighting > 0.0 and self.surface_source_mean is None:
            raise ValueError("DecoderConfig.surface_source_view_weighting weighs surface_source_mean's mean: set surface_source_mean too")


@dataclass(frozen=True)
class SamplingConfig:
    """Points along each target ray and the volume-rendering constant (spec sections 2-3)."""

    num_points: int = 96
    """P: coarse points per ray (stratified uniform in training, bin centres in evaluation)."""
    num_fine_points: int = 0
    """Extra importance-sampled points per ray for a second decoder; 0 = no fine pass."""
    spacing_scale: float = 25.0
    """Point spacing is multiplied by this in alpha = 1 - exp(-sigma * delta * scale) (the reference's 25)."""

    def __post_init__(self) -> None:
        require_positive(self, "num_points", "spacing_scale")
        if self.num_fine_points < 0:
            raise ValueError(f"SamplingConfig.num_fine_points must be >= 0, got {self.num_fine_points}")


@dataclass(frozen=True)
class ModelConfig:
    """The whole SlotLifter architecture."""

    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    slot_attention: SlotAttentionConfig = field(default_factory=SlotAttentionConfig)
    lifting: LiftingConfig = field(default_factory=LiftingConfig)
    decoder: DecoderConfig = field(default_factory=DecoderConfig)
    sampling: SamplingConfig = field(default_factory=SamplingConfig)

    def __post_init__(self) -> None:
        if self.decoder.separate_appearance and self.num_fine_points:
            raise ValueError("ModelConfig: decoder.separate_appearance is for single-pass models; set sampling.num_fine_points to 0")
        if self.point_dim % self.decoder.num_heads or (self.point_dim // self.decoder.self_attention_width_ratio) % self.decoder.num_heads:
            raise ValueError(
                f"ModelConfig: point_dim {self.point_dim} and point_dim/{self.decoder.self_attention_width_ratio} "
                f"must both be divisible by decoder.num_heads {self.decoder.num_heads}"
            )

    @property
    def reads_measured_depth(self) -> bool:
        """Whether the model uses `SourceViews.depth` when it is given (the encoder's depth input, the lifting's
        occlusion test or the decoder's free space and occlusion tests); callers without depth may pass none."""
        margins = (self.lifting.occlusion_margin, self.decoder.free_space_margin, self.decoder.occlusion_margin)
        return self.encoder.depth_input or any(margin is not None for margin in margins)

    # The short names other stages and the CLI use; each is stored once, in its sub-config.
    @property
    def num_slots(self) -> int:
        return self.slot_attention.num_slots

    @property
    def slot_dim(self) -> int:
        return self.slot_attention.slot_dim

    @property
    def slot_iters(self) -> int:
        return self.slot_attention.iterations

    @property
    def feature_dim(self) -> int:
        return self.encoder.feature_dim

    @property
    def point_dim(self) -> int:
        return self.lifting.point_dim

    @property
    def num_points(self) -> int:
        return self.sampling.num_points

    @property
    def num_fine_points(self) -> int:
        return self.sampling.num_fine_points


def _check_probability(config, name: str) -> None:
    if not 0.0 <= getattr(config, name) < 1.0:
        raise ValueError(f"{type(config).__name__}.{name} must be in [0, 1), got {getattr(config, name)!r}")
