"""What the rig's measured depth says about points (empty in front of a measured surface, hidden behind it)
and about rays (where along them the measured surface lies).

An RGB-D rig measures, for every source pixel, how far the first surface is. The radiance field's
density is learned and blurs at object silhouettes (a halo of density beside every object), and
colour blending cannot tell a view that sees a point from one whose pixel there shows an occluder
(a ghost of the occluder on the surface behind it). The measured depth answers both. Not in the
paper, which has RGB only.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor

from slotlifter_node.geometry.rays import camera_grid_rays, depth_points, in_image, project_points
from slotlifter_node.model.config import SurfaceSearch
from slotlifter_node.model.lifting import sample_maps, view_cosines
from slotlifter_node.types import SourceViews

# Where a view measured nothing (NaN: a sensor's hole, or nothing within range) neither test changes
# anything: the depth that stands in for it puts no point in front of it and none behind it.
_NOTHING_IN_FRONT = -1.0e4
_NOTHING_BEHIND = 1.0e4


def measured_free_space(points: Tensor, source: SourceViews, margin: float, neighbourhood: int = 3) -> Tensor:
    """points [B, N, 3] (model units) -> [B, N] bool: some source view sees the point more than
    `margin` (model units of z-depth) in front of the nearest surface it measured around the point's
    projection, so that an object's own silhouette is not carved away by the farther surface beside it.
    neighbourhood 3: the nearest of each pixel's 3x3 neighbourhood, read bilinearly between pixels (a
    pixel and more either side); 2: the nearest of the 2x2 pixels a bilinear read takes there, which
    leaves less of a halo beside a silhouette uncarved. Pixels without a measurement (a real sensor's
    hole is unknown, not empty) and their neighbours carve nothing."""
    if neighbourhood == 3:
        visible, z, nearest = _nearest_measured(points, source, _NOTHING_IN_FRONT)
    else:
        visible, z, nearest = _nearest_in_bilinear_support(points, source, _NOTHING_IN_FRONT)
    return (visible & (z < nearest - margin)).any(dim=1)


def measured_occlusion(points: Tensor, source: SourceViews, margin: float) -> Tensor:
    """points [B, N, 3] -> [B, V, N] bool: view v measured a surface more than `margin` nearer than
    the point within a pixel of its projection, so its pixels there may show the occluder. Pixels
    without a measurement occlude nothing (in simulation they are the room past the table, whose
    colour the blend must keep); a measured neighbour still does."""
    visible, z, nearest = _nearest_measured(points, source, _NOTHING_BEHIND)
    return visible & (z > nearest + margin)


def unseen_by_sources(points: Tensor, source: SourceViews, margin: float) -> Tensor:
    """points [B, N, 3] -> [B, N] bool: no source view sees the point: it lies outside every view's image (or
    behind its camera), or each view that has it in its image measured a surface more than `margin` (model units
    of z-depth) in front of it (`measured_occlusion`)."""
    visible, z, nearest = _nearest_measured(points, source, _NOTHING_BEHIND)
    return ~(visible & (z <= nearest + margin)).any(dim=1)


def _nearest_measured(points: Tensor, source: SourceViews, unmeasured: float) -> tuple[Tensor, Tensor, Tensor]:
    """points [B, N, 3] -> visible [B, V, N] (as `lifting.sample_maps`), the points' z-depth in
    each view [B, V, N], and the nearest depth measured in the 3x3 pixels around each projection
    [B, V, N] (bilinear between pixels of the min-filtered map), `unmeasured` standing in for NaN."""
    depth = _measured_depth(source).to(points.dtype).nan_to_num(nan=unmeasured)  # [B, V, H, W]
    nearest = -F.max_pool2d(-depth.flatten(0, 1)[:, None], kernel_size=3, stride=1, padding=1)
    (measured,), visible, z = sample_maps(points, source, [nearest.unflatten(0, depth.shape[:2])])
    return visible, z, measured[..., 0]


def _nearest_in_bilinear_support(points: Tensor, source: SourceViews, unmeasured: float) -> tuple[Tensor, Tensor, Tensor]:
    """points [B, N, 3] -> visible [B, V, N] (as `lifting.sample_maps`), the points' z-depth in each view [B, V, N],
    and the nearest depth measured among the 2x2 pixels whose centres surround each projection [B, V, N] (pixels
    past the image's border count for nothing), `unmeasured` standing in for NaN."""
    depth = _measured_depth(source).to(points.dtype).nan_to_num(nan=unmeasured).flatten(0, 1)[:, None]  # [B*V, 1, H, W]
    height, width = source.image_size
    uv, z = project_points(points, source.intrinsics, source.cam_to_world)  # [B, V, N, 2]
    visible = in_image(uv, z, height, width) & source.view_mask[..., None]
    # padded by a pixel all round, window (i, j) holds rows i-1, i and columns j-1, j of the image
    nearest = -F.max_pool2d(F.pad(-depth, (1, 1, 1, 1), value=float("-inf")), kernel_size=2, stride=1)  # [B*V, 1, H+1, W+1]
    col = ((uv[..., 0] - 0.5).floor() + 1).clamp(0, width).long()
    row = ((uv[..., 1] - 0.5).floor() + 1).clamp(0, height).long()
    windows = nearest.reshape(*z.shape[:2], -1)  # [B, V, (H+1)*(W+1)]
    return visible, z, windows.gather(-1, row * (width + 1) + col)


def _measured_depth(source: SourceViews) -> Tensor:
    """The source views' measured z-depth [B, V, H, W] (NaN: nothing measured), or a clear error without it."""
    if source.depth is None:
        raise ValueError("measured depth: the source views carry no depth (SourceViews.depth is None)")
    return source.depth


def beyond_measured(points: Tensor, source: SourceViews, margin: float) -> Tensor:
    """points [B, N, 3] (model units) -> [B, N] bool: the point lies more than `margin` (model units) outside
    the axis-aligned box of every point the source views measured. No view measured there, so nothing
    there is known to be solid: a rendered surface out there is the field guessing past its data (in
    simulation, on rays that pass the table and show the room). False everywhere for a scene with no
    measured point."""
    low, high = measured_bounds(source)
    outside = ((points < low[:, None] - margin) | (points > high[:, None] + margin)).any(dim=-1)
    return outside & (low <= high).all(dim=-1, keepdim=True)


def measured_bounds(source: SourceViews) -> tuple[Tensor, Tensor]:
    """-> low, high [B, 3]: the box of the source views' measured points (model units); low > high
    where a scene's views measured nothing. Padded views count for nothing."""
    origins, directions = camera_grid_rays(source.intrinsics, source.cam_to_world, *source.image_size)  # [B, V, H*W, 3]
    depth = _measured_depth(source).flatten(2).to(directions.dtype)  # [B, V, H*W]
    points = depth_points(origins, directions, source.cam_to_world, depth)
    measured = (depth.isfinite() & source.view_mask[:, :, None])[..., None]
    low = points.masked_fill(~measured, float("inf")).flatten(1, 2).amin(dim=1)
    high = points.masked_fill(~measured, float("-inf")).flatten(1, 2).amax(dim=1)
    return low, high


def measured_surface_distance(
    origins: Tensor, directions: Tensor, rendered: Tensor, source: SourceViews, search: SurfaceSearch, chunk_size: int = 4096,
    *, best_match: bool = False,
) -> tuple[Tensor, Tensor]:
    """Where the source views' measured depth puts the surface along rays.

    origins, directions [B, N, 3] model units (unit directions); rendered [B, N] the distance the
    model rendered along each ray. Searches `search.window` either side of it in steps
    of `search.step` for the nearest point that lies on some view's measured surface and that
    no view measured as empty. Returns distance [B, N] (the rendered one where nothing is found)
    and found [B, N] bool. Why: at an object's silhouette the rendered depth falls between the
    object and what lies behind it, on neither. chunk_size: rays searched at once (each tests
    2 * window / step points in every view). best_match: of the nearest run of such points, take
    the one whose z-depth lies closest to what a view measured, not the run's first (which lies
    up to `search.tolerance` in front of the surface: enough to blur texture read there). With
    `search.mesh_span`, a ray that passes through a source view's depth mesh among those points takes
    the nearest such crossing instead (`mesh_crossing`): the band's test, read across a silhouette,
    finds surfaces in the air beside it that no mesh has.
    """
    if origins.shape[1] > chunk_size:
        parts = [measured_surface_distance(origins[:, i : i + chunk_size], directions[:, i : i + chunk_size], rendered[:, i : i + chunk_size],
                                           source, search, chunk_size, best_match=best_match) for i in range(0, origins.shape[1], chunk_size)]
        return torch.cat([distance for distance, _ in parts], dim=1), torch.cat([found for _, found in parts], dim=1)
    step = search.step
    distances = searched_distances(rendered, search)  # [B, N, S]
    points = (origins[:, :, None] + directions[:, :, None] * distances[..., None]).flatten(1, 2)  # [B, N*S, 3]
    mismatch = measured_mismatch(points, source, depth_edge=search.depth_edge)[1].min(dim=1).values  # [B, N*S] the best view's
    candidate = ((mismatch < search.tolerance) & ~measured_free_space(points, source, search.free_space_margin, search.free_space_neighbourhood)).unflatten(1, distances.shape[1:])
    found = candidate.any(dim=-1)
    pick = candidate.to(torch.uint8).argmax(dim=-1, keepdim=True)  # the first candidate
    mismatch = mismatch.unflatten(1, distances.shape[1:])  # [B, N, S]
    if best_match:
        pick = _best_in_first_run(candidate, mismatch, pick)
    distance = distances.gather(-1, pick)[..., 0]
    if search.refine:
        distance = distance + _refined_offset(mismatch, pick, step)
    distance = torch.where(found, distance, rendered)
    if search.mesh_span is not None:
        crossing, crossed = mesh_crossing(origins, directions, distances, source, search.mesh_span)
        distance, found = torch.where(crossed, crossing, distance), found | crossed
    return distance, found


def searched_distances(rendered: Tensor, search: SurfaceSearch) -> Tensor:
    """rendered [B, N] -> the distances [B, N, S] `measured_surface_distance` tests along each ray: `search.window`
    either side of the rendered one in steps of `search.step`, none behind the ray's origin."""
    offsets = torch.arange(-search.window, search.window + search.step / 2, search.step, dtype=rendered.dtype, device=rendered.device)
    return (rendered[..., None] + offsets).clamp_min(0.0)


def mesh_crossing(origins: Tensor, directions: Tensor, distances: Tensor, source: SourceViews, span: float) -> tuple[Tensor, Tensor]:
    """Where rays first pass through a source view's measured depth taken as a surface: each 2x2 quad of pixel
    centres whose measured z-depths lie within a factor (1 + span) of each other is a bilinear patch; a quad across a
    silhouette (or a hole) is none, so no surface hangs between an object and the table behind it.

    origins, directions [B, N, 3]; distances [B, N, S] increasing along each ray, the points tested. A ray crosses
    view v's surface between two neighbouring points that lie on opposite sides of it (either way: a novel ray that
    starts in the shadow v's surface casts comes out through it), both on patches that join (their depths within the
    factor). Returns the distance [B, N] of the nearest crossing of any view (linear between the two points) and
    crossed [B, N] bool (the distance is 0 where not)."""
    points = origins[:, :, None] + directions[:, :, None] * distances[..., None]  # [B, N, S, 3]
    behind, on_patch, surface = _patch_offset(points.flatten(1, 2), source, span)  # [B, V, N*S] each
    behind, on_patch, surface = (x.unflatten(-1, distances.shape[1:]) for x in (behind, on_patch, surface))
    joined = (surface[..., 1:] - surface[..., :-1]).abs() <= span * torch.minimum(surface[..., 1:], surface[..., :-1])
    before, after = behind[..., :-1], behind[..., 1:]
    crosses = on_patch[..., :-1] & on_patch[..., 1:] & joined & ((before <= 0) != (after <= 0))  # [B, V, N, S-1]
    drop = before - after
    fraction = (before / torch.where(drop.abs() > 1e-12, drop, torch.ones_like(drop))).clamp(0.0, 1.0)
    at = distances[:, None, :, :-1] + fraction * (distances[:, None, :, 1:] - distances[:, None, :, :-1])
    nearest = at.masked_fill(~crosses, float("inf")).amin(dim=-1).amin(dim=1)  # [B, N]
    crossed = nearest.isfinite()
    return torch.where(crossed, nearest, torch.zeros_like(nearest)), crossed


def _patch_offset(points: Tensor, source: SourceViews, span: float) -> tuple[Tensor, Tensor, Tensor]:
    """points [B, M, 3] -> how far behind view v's measured surface each lies (z-depth minus the bilinear depth of the
    quad of pixel centres around its projection) [B, V, M], whether that quad is a patch (in the image, every corner
    measured, the corners' depths within a factor 1 + span) [B, V, M], and that depth [B, V, M]."""
    corner, fx, fy, inside, z = quad_corners(points, source)
    low, high = torch.stack(corner).aminmax(dim=0)
    on_patch = inside & low.isfinite() & high.isfinite() & (high <= (1.0 + span) * low)
    surface = (corner[0] * (1 - fx) + corner[1] * fx) * (1 - fy) + (corner[2] * (1 - fx) + corner[3] * fx) * fy
    surface = surface.masked_fill(~on_patch, 0.0)
    return z - surface, on_patch, surface


def quad_corners(points: Tensor, source: SourceViews) -> tuple[list[Tensor], Tensor, Tensor, Tensor, Tensor]:
    """points [B, M, 3] -> the measured depths [B, V, M] of the 2x2 pixel centres around each projection (top-left,
    top-right, bottom-left, bottom-right; NaN where unmeasured), the projection's place between them (fx, fy in [0, 1],
    [B, V, M] each), whether the quad lies in the image in front of the camera [B, V, M], and the z-depth [B, V, M]."""
    depth = _measured_depth(source).to(points.dtype)  # [B, V, H, W]
    height, width = source.image_size
    uv, z = project_points(points, source.intrinsics, source.cam_to_world)  # [B, V, M, 2], [B, V, M]
    x, y = uv[..., 0] - 0.5, uv[..., 1] - 0.5  # pixel-centre coordinates
    col, row = x.floor(), y.floor()
    inside = (z > 0) & (col >= 0) & (col <= width - 2) & (row >= 0) & (row <= height - 2) & source.view_mask[..., None]
    col, row = col.clamp(0, width - 2).long(), row.clamp(0, height - 2).long()
    flat = depth.flatten(2)  # [B, V, H*W]
    corner = [flat.gather(-1, (row + dr) * width + col + dc) for dr in (0, 1) for dc in (0, 1)]
    return corner, x - col, y - row, inside, z


def _refined_offset(mismatch: Tensor, pick: Tensor, step: float) -> Tensor:
    """mismatch [B, N, S] along each ray, pick [B, N, 1] -> [B, N] the offset from the picked sample, within a
    step, to the zero of the V through it and its better neighbour (the mismatch near a surface grows with the
    distance from it, the same slope either side); 0 where a neighbour is off the ray or no view sees it."""
    last = mismatch.shape[-1] - 1
    at = mismatch.gather(-1, pick)[..., 0]
    before = mismatch.gather(-1, (pick - 1).clamp_min(0))[..., 0].masked_fill(pick[..., 0] == 0, float("inf"))
    after = mismatch.gather(-1, (pick + 1).clamp_max(last))[..., 0].masked_fill(pick[..., 0] == last, float("inf"))
    toward_after = after < before
    neighbour = torch.where(toward_after, after, before)
    offset = step * at / (at + neighbour).clamp_min(1e-12)
    offset = torch.where(toward_after, offset, -offset)
    return torch.where(torch.isfinite(neighbour) & torch.isfinite(at), offset, torch.zeros_like(offset))


def _best_in_first_run(candidate: Tensor, mismatch: Tensor, first: Tensor) -> Tensor:
    """candidate [B, N, S] bool, mismatch [B, N, S], first [B, N, 1] each ray's first candidate ->
    [B, N, 1] the index of least mismatch among the candidates that follow it without a gap."""
    index = torch.arange(candidate.shape[-1], device=candidate.device)
    gap_after = ~candidate & (index > first)
    run_end = torch.where(gap_after.any(dim=-1, keepdim=True), gap_after.to(torch.uint8).argmax(dim=-1, keepdim=True), candidate.shape[-1])
    in_run = (index >= first) & (index < run_end)
    return mismatch.masked_fill(~in_run, float("inf")).argmin(dim=-1, keepdim=True)


def mean_source_colour(
    points: Tensor, source: SourceViews, tolerance: float, depth_edge: float | None = None,
    directions: Tensor | None = None, view_weighting: float = 0.0,
) -> tuple[Tensor, Tensor]:
    """points [B, N, 3] -> the mean colour [B, N, 3] of the source pixels (bilinear; `measured_mismatch`'s
    depth_edge) whose measured depth lies within `tolerance` of the point's z-depth in their view, and [B, N]
    bool: some pixel does (the colour is 0 where none does). directions [B, N, 3] (unit) the rays the points
    lie on: with view_weighting k > 0 each view's pixel weighs exp(k (c - c_best)), c the cosine between the
    ray and the view's own ray to the point, c_best the largest among the views that see it."""
    (colours,), seen = on_measured_surface(points, source, tolerance, [source.images], depth_edge)  # [B, V, N, 3], [B, V, N]
    weight = seen.to(colours.dtype)
    if view_weighting > 0.0:
        if directions is None:
            raise ValueError("mean_source_colour: view_weighting needs the rays' directions")
        closeness = view_cosines(points, directions, source).masked_fill(~seen, float("-inf"))  # [B, V, N]
        best = closeness.amax(dim=1, keepdim=True).clamp_min(-1.0)  # -1 where no view sees the point
        weight = torch.exp(view_weighting * (closeness - best))  # 0 for the views that do not see it
    weight = weight[..., None]
    total = weight.sum(dim=1)  # [B, N, 1]
    return (colours * weight).sum(dim=1) / total.clamp_min(1e-12), seen.any(dim=1)


def on_measured_surface(
    points: Tensor, source: SourceViews, tolerance: float, maps: list[Tensor] = (), depth_edge: float | None = None,
) -> tuple[list[Tensor], Tensor]:
    """points [B, N, 3] -> `maps` sampled there ([B, V, N, C] each, as `sample_maps`) and [B, V, N]
    bool: the point's z-depth in view v is within `tolerance` of the depth v measured there (never
    where it measured none; depth_edge as `measured_mismatch`'s)."""
    sampled, mismatch = measured_mismatch(points, source, maps, depth_edge)
    return sampled, mismatch < tolerance


def measured_mismatch(points: Tensor, source: SourceViews, maps: list[Tensor] = (), depth_edge: float | None = None) -> tuple[list[Tensor], Tensor]:
    """points [B, N, 3] -> `maps` sampled there (as `sample_maps`) and [B, V, N] how far (model
    units of z-depth) each point lies from the surface view v measured at its projection; inf
    where the view does not see the point or measured nothing there. depth_edge: where the depth of
    the 3x3 pixels around the projection spans more than this (a silhouette), the depth and the maps
    are read from the nearest pixel, not bilinearly: a blend of the near and the far
    depth there is a surface in the air, and a blend of their colours belongs to neither (None: bilinear
    everywhere)."""
    smooth = [*maps, source.depth[:, :, None]]
    sharp = [] if depth_edge is None else [*smooth, _depth_span(source.depth)]
    values, visible, z = sample_maps(points, source, smooth, nearest_maps=sharp)
    *sampled, measured = values[: len(smooth)]
    if depth_edge is not None:
        *nearest, span = values[len(smooth) :]
        at_edge = span > depth_edge  # [B, V, N, 1]
        *sampled, measured = [torch.where(at_edge, n, b) for n, b in zip(nearest, [*sampled, measured])]
    mismatch = (z - measured[..., 0]).abs()
    return sampled, mismatch.masked_fill(~visible | mismatch.isnan(), float("inf"))


def _depth_span(depth: Tensor) -> Tensor:
    """depth [B, V, H, W] -> [B, V, 1, H, W] max minus min over each pixel's 3x3 neighbourhood; NaN where any
    of them measured nothing (a hole's rim is no edge: read bilinearly, it stays unmeasured, so that the search
    puts no surface where a view saw past the table; read from the nearest pixel, the backdrop lost 0.56 dB on val
    scenes 40-49 and 0.21 on 50-59, models/slotlifter-tabletop.md, session 42)."""
    flat = depth.flatten(0, 1)[:, None]
    span = F.max_pool2d(flat, 3, stride=1, padding=1) + F.max_pool2d(-flat, 3, stride=1, padding=1)  # max_pool2d keeps NaN
    return span.unflatten(0, depth.shape[:2])
