"""Measured depth in the model (decoder.free_space_margin, decoder.occlusion_margin, decoder.surface_colour,
decoder.backdrop_beyond_measured, decoder.surface_source_mean, decoder.surface_source_view_weighting, decoder.surface_search, decoder.unseen_surface_fill): which points the rig's depth empties, which views it
says cannot see a point, where it puts the surface, the box it measured anything in, and the colour its pixels agree on."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from model_fixtures import random_source, rays_of_view, tiny_config

from slotlifter_node.geometry.rays import project_points
from slotlifter_node.model.measured_depth import (
    SurfaceSearch,
    _best_in_first_run,
    beyond_measured,
    measured_bounds,
    mean_source_colour,
    measured_free_space,
    measured_mismatch,
    measured_occlusion,
    measured_surface_distance,
    mesh_crossing,
    unseen_by_sources,
)
from slotlifter_node.model.lifting import sample_views
from slotlifter_node.model.render import beyond_far_weight
from slotlifter_node.model.slotlifter import SlotLifter
from slotlifter_node.types import RenderOutput

SIZE = 16


def _one_view_with_depth(depth: torch.Tensor):
    """One 16x16 view of batch 1 whose measured z-depth is `depth` [H, W]."""
    source = random_source(1, 1, SIZE, SIZE)
    return dataclasses.replace(source, depth=depth[None, None].clone())


def _points_through_pixel(source, row: float, col: float, z: torch.Tensor) -> torch.Tensor:
    """[1, N, 3] points on the ray of pixel (row, col) of view 0 at z-depths z [N] (a fraction: between pixels)."""
    k, pose = source.intrinsics[0, 0], source.cam_to_world[0, 0]
    pixel = torch.tensor([(col + 0.5 - k[0, 2]) / k[0, 0], (row + 0.5 - k[1, 2]) / k[1, 1], 1.0])
    camera_points = pixel[None] * z[:, None]
    points = camera_points @ pose[:3, :3].T + pose[:3, 3]
    _, projected_z = project_points(points[None], source.intrinsics, source.cam_to_world)
    torch.testing.assert_close(projected_z[0, 0], z)  # the fixture's cameras look along +z
    return points[None]


def test_points_in_front_of_the_measured_surface_are_free_and_the_rest_are_not():
    source = _one_view_with_depth(torch.full((SIZE, SIZE), 3.0))
    z = torch.tensor([1.0, 2.9, 2.99, 3.0, 3.5])
    free = measured_free_space(_points_through_pixel(source, 8, 8, z), source, margin=0.05)
    assert free[0].tolist() == [True, True, False, False, False]


def test_a_pixel_without_measurement_and_its_neighbours_carve_nothing():
    depth = torch.full((SIZE, SIZE), 3.0)
    depth[8, 8] = float("nan")
    source = _one_view_with_depth(depth)
    z = torch.tensor([1.0, 2.0])
    assert not measured_free_space(_points_through_pixel(source, 8, 9, z), source, margin=0.05).any()
    assert measured_free_space(_points_through_pixel(source, 8, 11, z), source, margin=0.05).all()


def test_an_object_silhouette_is_not_carved_by_the_farther_surface_beside_it():
    depth = torch.full((SIZE, SIZE), 3.0)
    depth[:, :8] = 2.0  # an object on the left half, the table farther on the right
    source = _one_view_with_depth(depth)
    on_the_object_edge = _points_through_pixel(source, 8, 7, torch.tensor([2.0]))
    in_front_of_the_table = _points_through_pixel(source, 8, 10, torch.tensor([2.0]))
    assert not measured_free_space(on_the_object_edge, source, margin=0.05).any()
    assert measured_free_space(in_front_of_the_table, source, margin=0.05).all()


def test_the_bilinear_support_carves_the_halo_beside_a_silhouette_but_not_the_silhouette():
    depth = torch.full((SIZE, SIZE), 3.0)
    depth[:, :8] = 2.0  # an object on the left half, the table farther on the right
    source = _one_view_with_depth(depth)
    z = torch.tensor([2.0])
    next_to_the_object = _points_through_pixel(source, 8, 8, z)  # in front of the table's first pixel
    on_the_object_edge = _points_through_pixel(source, 8, 7, z)
    between_them = _points_through_pixel(source, 8, 7.5, z)
    assert not measured_free_space(next_to_the_object, source, margin=0.05, neighbourhood=3).any()
    assert measured_free_space(next_to_the_object, source, margin=0.05, neighbourhood=2).all()
    for point in (on_the_object_edge, between_them):
        assert not measured_free_space(point, source, margin=0.05, neighbourhood=2).any()


def test_the_bilinear_support_ignores_what_lies_past_the_image_border():
    depth = torch.full((SIZE, SIZE), 3.0)
    depth[:, 0] = 2.0
    source = _one_view_with_depth(depth)
    z = torch.tensor([2.5])
    assert not measured_free_space(_points_through_pixel(source, 8, -0.4, z), source, margin=0.05, neighbourhood=2).any()
    assert measured_free_space(_points_through_pixel(source, 8, SIZE - 0.6, z), source, margin=0.05, neighbourhood=2).all()


def test_a_surface_search_rejects_a_free_space_neighbourhood_other_than_2_or_3():
    with pytest.raises(ValueError, match="free_space_neighbourhood must be 2 or 3"):
        SurfaceSearch(free_space_neighbourhood=1)


def test_the_rays_rendered_as_background_take_the_search_with_the_background_neighbourhood():
    """decoder.background_free_space_neighbourhood: where the model renders the background slot (probability over a
    half) and the 2x2 search finds a surface, the colour reads that one; elsewhere the shipped search's."""
    depth = torch.full((1, 2, 32, 32), 2.5)
    depth[0, 0, :, :14] = 2.0  # an object's edge in view 0, the table behind it
    source = dataclasses.replace(random_source(1, 2), depth=depth)
    config = tiny_config()
    model = SlotLifter(dataclasses.replace(config, decoder=dataclasses.replace(config.decoder, background_free_space_neighbourhood=2))).eval()
    rays = rays_of_view(source, 0)
    background = torch.arange(rays.origins.shape[1]) % 2 == 0  # [R]
    probs = torch.where(background[:, None], torch.tensor([0.9, 0.05, 0.05]), torch.tensor([0.1, 0.8, 0.1]))[None]
    rendered = RenderOutput(rgb=None, depth=torch.full(rays.origins.shape[:2], 2.4), opacity=torch.ones(rays.origins.shape[:2]), slot_probs=probs)
    search = model.config.decoder.surface_search
    shipped, found = measured_surface_distance(rays.origins, rays.directions, rendered.depth, source, search, best_match=True)
    sharp, found_sharp = measured_surface_distance(rays.origins, rays.directions, rendered.depth, source,
                                                   dataclasses.replace(search, free_space_neighbourhood=2), best_match=True)
    differ = (((shipped - sharp).abs() > 1e-3) | (found != found_sharp))[0]
    assert (differ & background).any() and (differ & ~background).any()  # both kinds of ray exercised
    distance, found_any = model._measured_surface(rays, rendered, source)
    use = background & found_sharp[0]
    torch.testing.assert_close(distance[0], torch.where(use, sharp[0], shipped[0]))
    assert torch.equal(found_any[0], found[0] | use)


def test_the_colour_search_takes_the_mesh_crossing_over_both_of_its_searches():
    """With surface_search.mesh_span and the background neighbourhood, the model crosses the meshes once and lets the
    crossing win over either search's surface, as each search with the mesh would (and finds what none of them does)."""
    depth = torch.full((1, 2, 32, 32), 2.5)
    depth[0, 0, :, :14] = 2.0
    source = dataclasses.replace(random_source(1, 2), depth=depth)
    config = tiny_config()
    search = dataclasses.replace(config.decoder.surface_search, mesh_span=0.03)
    decoder = dataclasses.replace(config.decoder, background_free_space_neighbourhood=2, surface_search=search)
    model = SlotLifter(dataclasses.replace(config, decoder=decoder)).eval()
    rays = rays_of_view(source, 0)
    background = torch.arange(rays.origins.shape[1]) % 2 == 0
    probs = torch.where(background[:, None], torch.tensor([0.9, 0.05, 0.05]), torch.tensor([0.1, 0.8, 0.1]))[None]
    rendered = RenderOutput(rgb=None, depth=torch.full(rays.origins.shape[:2], 2.4), opacity=torch.ones(rays.origins.shape[:2]), slot_probs=probs)
    meshed, found = measured_surface_distance(rays.origins, rays.directions, rendered.depth, source, search, best_match=True)
    sharp, found_sharp = measured_surface_distance(rays.origins, rays.directions, rendered.depth, source,
                                                   dataclasses.replace(search, free_space_neighbourhood=2), best_match=True)
    use = background & found_sharp[0]
    distance, found_any = model._measured_surface(rays, rendered, source)
    torch.testing.assert_close(distance[0], torch.where(use, sharp[0], meshed[0]))
    assert torch.equal(found_any[0], found[0] | use)
    banded, _ = measured_surface_distance(rays.origins, rays.directions, rendered.depth, source, dataclasses.replace(search, mesh_span=None), best_match=True)
    assert ((banded - meshed).abs() > 1e-4).any()  # the mesh changed some rays' surface


def test_a_background_free_space_neighbourhood_other_than_2_or_3_is_refused():
    with pytest.raises(ValueError, match="free_space_neighbourhood must be 2 or 3"):
        dataclasses.replace(tiny_config().decoder, background_free_space_neighbourhood=4)


def test_a_view_that_measured_a_nearer_surface_cannot_see_the_point_behind_it():
    depth = torch.full((SIZE, SIZE), 3.0)
    depth[:, 11:] = float("nan")  # nothing measured on the right: the room past the table
    source = _one_view_with_depth(depth)
    z = torch.tensor([2.0, 3.0, 3.05, 3.2])
    occluded = measured_occlusion(_points_through_pixel(source, 8, 8, z), source, margin=0.1)
    assert occluded[0, 0].tolist() == [False, False, False, True]
    past_the_table = _points_through_pixel(source, 8, 14, torch.tensor([2.0, 9.0]))
    assert not measured_occlusion(past_the_table, source, margin=0.1).any()
    beside_the_table = _points_through_pixel(source, 8, 11, torch.tensor([9.0]))
    assert measured_occlusion(beside_the_table, source, margin=0.1).all()  # its measured neighbour is nearer


def test_occluded_views_lose_the_blend_and_only_the_blend():
    """With every view occluded everywhere, the blend has nothing to read and colour changes, while
    depth and slot probabilities (lifting, density) stay exactly as without the option."""
    torch.manual_seed(0)
    source = dataclasses.replace(random_source(1, 2), depth=torch.full((1, 2, 32, 32), 0.5))  # a wall right in front
    plain = SlotLifter(tiny_config(beyond_paper=True, colour_blending=True)).eval()
    with torch.no_grad():
        plain.decoder.colour_blending.mix.bias.fill_(5.0)  # the blend's share near 1, so the views' colours show
    occluding = SlotLifter(dataclasses.replace(plain.config, decoder=dataclasses.replace(plain.config.decoder, occlusion_margin=0.1))).eval()
    occluding.load_state_dict(plain.state_dict())
    rays = rays_of_view(source, 0)
    with torch.no_grad():
        before = plain.render_rays(plain.encode_scene(source), rays)
        after = occluding.render_rays(occluding.encode_scene(source), rays)
    torch.testing.assert_close(after.depth, before.depth)
    torch.testing.assert_close(after.slot_probs, before.slot_probs)
    assert (after.rgb - before.rgb).abs().max() > 1e-3


def _lifting_model(margin: float | None) -> SlotLifter:
    torch.manual_seed(0)
    config = tiny_config()
    return SlotLifter(dataclasses.replace(config, lifting=dataclasses.replace(config.lifting, occlusion_margin=margin))).eval()


def _view0_points_and_samples(model: SlotLifter, source):
    """Points along every ray of view 0 (z-depths 1-4) and what both views show there."""
    rays = rays_of_view(source, 0)
    t = torch.linspace(1.0, 4.0, 8)
    points = (rays.origins[:, :, None] + t[:, None] * rays.directions[:, :, None]).reshape(1, -1, 3)
    encoding = model.encode_scene(source)
    return points, sample_views(points, source, encoding.features)


def test_lifting_leaves_out_a_view_that_measured_an_occluder_in_front_of_the_point():
    depth = torch.full((1, 2, 32, 32), 10.0)
    depth[:, 1] = 0.5  # view 1 has a wall right in front of it: its pixels show the wall, not the points
    source = dataclasses.replace(random_source(1, 2), depth=depth)
    model = _lifting_model(0.05)
    with torch.no_grad():
        points, samples = _view0_points_and_samples(model, source)
        lifted = model._lifting_views(samples, points, source)
    assert samples.visible[:, 1].any()  # the check below can fail
    assert not lifted.visible[:, 1].any()
    assert torch.equal(lifted.visible[:, 0], samples.visible[:, 0])


def test_a_point_every_view_has_hidden_keeps_the_views_that_have_it_in_their_images():
    source = dataclasses.replace(random_source(1, 2), depth=torch.full((1, 2, 32, 32), 0.5))
    model = _lifting_model(0.05)
    with torch.no_grad():
        points, samples = _view0_points_and_samples(model, source)
        lifted = model._lifting_views(samples, points, source)
    assert torch.equal(lifted.visible, samples.visible)


def test_the_lifting_occlusion_test_reaches_the_slots_and_changes_nothing_when_no_view_is_occluded():
    plain = _lifting_model(None)
    occluding = _lifting_model(0.05)
    occluding.load_state_dict(plain.state_dict())
    rays = rays_of_view(random_source(1, 2), 0)
    rendered = {}
    for wall in (0.5, 10.0):
        depth = torch.full((1, 2, 32, 32), 10.0)
        depth[:, 1] = wall
        source = dataclasses.replace(random_source(1, 2), depth=depth)
        with torch.no_grad():
            rendered[wall] = [model.render_rays(model.encode_scene(source), rays) for model in (plain, occluding)]
    before, after = rendered[0.5]
    assert (after.slot_probs - before.slot_probs).abs().max() > 1e-3
    before, after = rendered[10.0]
    torch.testing.assert_close(after.slot_probs, before.slot_probs)
    torch.testing.assert_close(after.depth, before.depth)


def test_the_lifting_occlusion_margin_must_be_positive_and_makes_the_model_read_depth():
    with pytest.raises(ValueError, match="occlusion_margin"):
        dataclasses.replace(tiny_config().lifting, occlusion_margin=0.0)
    assert not tiny_config().reads_measured_depth
    assert _lifting_model(0.05).config.reads_measured_depth


def test_no_depth_is_a_clear_error():
    source = random_source(1, 1, SIZE, SIZE)
    with pytest.raises(ValueError, match="no depth"):
        measured_free_space(torch.zeros(1, 2, 3), source, margin=0.05)


def test_a_source_view_renders_nothing_in_front_of_its_measured_depth():
    """Random weights put density anywhere; with the option on, no ray of the view that measured
    depth 2.5 everywhere ends before 2.5 - margin (its rendered distance is at least its z-depth)."""
    torch.manual_seed(0)
    margin, measured = 0.1, 2.5
    source = dataclasses.replace(random_source(1, 2), depth=torch.full((1, 2, 32, 32), measured))
    plain = SlotLifter(tiny_config()).eval()
    carving = SlotLifter(dataclasses.replace(plain.config, decoder=dataclasses.replace(plain.config.decoder, free_space_margin=margin))).eval()
    carving.load_state_dict(plain.state_dict())
    rays = rays_of_view(source, 0)
    with torch.no_grad():
        before = plain.render_rays(plain.encode_scene(source), rays).depth
        after = carving.render_rays(carving.encode_scene(source), rays).depth
    assert (before < measured - margin).any()  # the check below can fail
    assert (after >= measured - margin - 1e-4).all()


@pytest.mark.parametrize("name", ["free_space_margin", "occlusion_margin"])
def test_a_negative_margin_is_refused(name):
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(tiny_config().decoder, **{name: -0.1})


def test_surface_colour_recolours_only_the_rays_with_a_measured_surface_and_changes_nothing_else():
    """decoder.surface_colour reads colour at the measured surface: depth, opacity and slot
    probabilities stay as volume rendering gives them, rays whose search finds no surface keep their
    colour, the others take a new one; in training and without depth nothing changes."""
    torch.manual_seed(0)
    measured = dataclasses.replace(random_source(1, 2), depth=torch.full((1, 2, 32, 32), 2.5))
    plain = SlotLifter(tiny_config(beyond_paper=True, colour_blending=True)).eval()
    surface = SlotLifter(dataclasses.replace(plain.config, decoder=dataclasses.replace(plain.config.decoder, surface_colour=True))).eval()
    surface.load_state_dict(plain.state_dict())
    rays = rays_of_view(measured, 0)
    with torch.no_grad():
        before = plain.render_rays(plain.encode_scene(measured), rays)
        after = surface.render_rays(surface.encode_scene(measured), rays)
        _, found = measured_surface_distance(rays.origins, rays.directions, before.depth, measured, SurfaceSearch(), best_match=True)
        without_depth = dataclasses.replace(measured, depth=None)
        unchanged = surface.render_rays(surface.encode_scene(without_depth), rays).rgb
        expected = plain.render_rays(plain.encode_scene(without_depth), rays).rgb
    for name in ("depth", "opacity", "slot_probs"):
        torch.testing.assert_close(getattr(after, name), getattr(before, name))
    assert found.any() and not found.all()  # both branches below are exercised
    torch.testing.assert_close(after.rgb[~found], before.rgb[~found])
    assert (after.rgb[found] - before.rgb[found]).abs().max() > 1e-3
    torch.testing.assert_close(unchanged, expected)
    surface.train()
    assert surface._with_measured_colour(surface.decoder, None, rays, None, before, None, None, None) is before


def _ray_along_pixel(source, row: int, col: int) -> tuple[torch.Tensor, torch.Tensor, float]:
    """The ray of pixel (row, col) of view 0 from its point at z-depth 1: origins, directions [1, 1, 3], and the
    distance along it per unit of z-depth."""
    points = _points_through_pixel(source, row, col, torch.tensor([1.0, 2.0]))
    per_unit_z = (points[0, 1] - points[0, 0]).norm().item()
    return points[:, :1], (points[:, 1:] - points[:, :1]) / per_unit_z, per_unit_z


def test_the_best_match_lies_on_the_surface_and_the_first_candidate_in_front_of_it():
    source = _one_view_with_depth(torch.full((SIZE, SIZE), 3.0))
    origins, directions, per_unit_z = _ray_along_pixel(source, 8, 8)
    surface = 2.0 * per_unit_z  # the measured z-depth 3, two units past the origin's 1
    rendered = torch.tensor([[surface - 0.3]])  # short of it, inside the window
    search = SurfaceSearch()
    first, found = measured_surface_distance(origins, directions, rendered, source, search)
    best, _ = measured_surface_distance(origins, directions, rendered, source, search, best_match=True)
    assert found.all()
    assert abs(best.item() - surface) <= search.step / 2 + 1e-5
    assert first.item() < surface - search.step / 2


@pytest.mark.parametrize("short_by", [0.303, 0.297, 0.2975])
def test_refine_puts_the_found_point_on_the_surface_between_the_search_steps(short_by):
    source = _one_view_with_depth(torch.full((SIZE, SIZE), 3.0))
    origins, directions, per_unit_z = _ray_along_pixel(source, 8, 8)
    surface = 2.0 * per_unit_z
    rendered = torch.tensor([[surface - short_by]])  # the surface off the search's grid of steps
    coarse, _ = measured_surface_distance(origins, directions, rendered, source, SurfaceSearch(), best_match=True)
    refined, found = measured_surface_distance(origins, directions, rendered, source, SurfaceSearch(refine=True), best_match=True)
    assert found.all()
    assert abs(coarse.item() - surface) > 1e-3
    assert abs(refined.item() - surface) < 1e-4


def test_depth_edge_reads_a_silhouette_from_the_nearest_pixel_not_a_surface_in_the_air():
    """Columns left of 8 measured 2, the rest 3: bilinearly, a point between columns 7 and 8 at z-depth 2.5
    lies on the measured surface; read from the nearest pixel it lies half a unit off either."""
    depth = torch.full((SIZE, SIZE), 3.0)
    depth[:, :8] = 2.0
    source = _one_view_with_depth(depth)
    in_the_air = _points_through_pixel(source, 8, 7.5, torch.tensor([2.5]))
    assert measured_mismatch(in_the_air, source)[1].item() < 1e-4
    torch.testing.assert_close(measured_mismatch(in_the_air, source, depth_edge=0.1)[1], torch.full((1, 1, 1), 0.5))
    smooth = _points_through_pixel(source, 8, 3.5, torch.tensor([2.0]))  # between two pixels of one surface
    (colour,), _ = measured_mismatch(smooth, source, [source.images], depth_edge=0.1)
    (bilinear,), _ = measured_mismatch(smooth, source, [source.images])
    torch.testing.assert_close(colour, bilinear)  # away from an edge the maps are read bilinearly still


def test_depth_edge_leaves_a_hole_s_rim_unmeasured():
    depth = torch.full((SIZE, SIZE), 3.0)
    depth[:, 8:] = float("nan")
    depth[:, :4] = 2.0  # an edge beside the hole's rim, not in its neighbourhood
    source = _one_view_with_depth(depth)
    rim = _points_through_pixel(source, 8, 7.4, torch.tensor([3.0]))  # on pixel 7, its bilinear footprint in the hole
    assert measured_mismatch(rim, source, depth_edge=0.1)[1].isinf().all()
    edge = _points_through_pixel(source, 8, 3.4, torch.tensor([3.0]))  # on pixel 3 (depth 2) beside pixel 4 (depth 3)
    assert measured_mismatch(edge, source, depth_edge=0.1)[1].item() == pytest.approx(1.0)


def _ray_between(source, start: tuple[float, float, float], end: tuple[float, float, float]):
    """The ray from view 0's point at (row, col, z-depth) `start` through its point at `end`: origins, directions
    [1, 1, 3] and the distance from one to the other."""
    a = _points_through_pixel(source, start[0], start[1], torch.tensor([start[2]]))
    b = _points_through_pixel(source, end[0], end[1], torch.tensor([end[2]]))
    length = (b - a).norm().item()
    return a, (b - a) / length, length


@pytest.mark.parametrize("end", [(8.0, 12.0), (5.3, 9.7)])
def test_a_ray_crosses_the_measured_depth_mesh_where_it_meets_the_surface(end):
    source = _one_view_with_depth(torch.full((SIZE, SIZE), 3.0))
    origins, directions, length = _ray_between(source, (8.0, 4.0, 1.0), (*end, 3.0))  # oblique, to a point on the plane
    distances = torch.arange(0.0, 2.0 * length, 0.05)[None, None]  # steps that miss the surface itself
    crossing, crossed = mesh_crossing(origins, directions, distances, source, span=0.03)
    assert crossed.all()
    assert crossing.item() == pytest.approx(length, abs=1e-4)


def test_a_ray_from_behind_the_measured_depth_mesh_crosses_it_on_the_way_out():
    """A ray that starts in the shadow of view 0's surface (z-depth 5, behind the plane at 3) and comes out towards
    the camera (to z-depth 1) meets the surface where its z-depth passes 3, half way."""
    source = _one_view_with_depth(torch.full((SIZE, SIZE), 3.0))
    origins, directions, length = _ray_between(source, (8.0, 4.0, 5.0), (8.0, 12.0, 1.0))
    distances = torch.arange(0.0, length, 0.05)[None, None]
    crossing, crossed = mesh_crossing(origins, directions, distances, source, span=0.03)
    assert crossed.all()
    assert crossing.item() == pytest.approx(length / 2, abs=1e-4)


def test_no_mesh_hangs_across_a_silhouette_where_a_bilinear_read_finds_a_surface_in_the_air():
    """Columns left of 8 measured 2, the rest 3: the ray of the point between columns 7 and 8 passes, bilinearly,
    a surface at z-depth 2.5 that no object has; as a mesh that quad is none, and the ray through column 3 meets 2."""
    depth = torch.full((SIZE, SIZE), 3.0)
    depth[:, :8] = 2.0
    source = _one_view_with_depth(depth)
    distances = torch.arange(0.0, 4.0, 0.01)[None, None]
    origins, directions, _ = _ray_along_pixel(source, 8, 7.5)
    assert not mesh_crossing(origins, directions, distances, source, span=0.03)[1].any()
    origins, directions, per_unit_z = _ray_along_pixel(source, 8, 3)
    crossing, crossed = mesh_crossing(origins, directions, distances, source, span=0.03)
    assert crossed.all() and crossing.item() == pytest.approx(1.0 * per_unit_z, abs=1e-4)  # from z-depth 1 to 2


def test_no_mesh_covers_a_quad_with_a_pixel_that_measured_nothing():
    depth = torch.full((SIZE, SIZE), 3.0)
    depth[8, 8] = float("nan")
    source = _one_view_with_depth(depth)
    distances = torch.arange(0.0, 4.0, 0.01)[None, None]
    origins, directions, _ = _ray_along_pixel(source, 8, 8)  # every quad around this pixel has it as a corner
    assert not mesh_crossing(origins, directions, distances, source, span=0.03)[1].any()
    origins, directions, _ = _ray_along_pixel(source, 4, 4)
    assert mesh_crossing(origins, directions, distances, source, span=0.03)[1].all()


def test_the_surface_search_takes_the_mesh_crossing_where_a_ray_has_one():
    source = _one_view_with_depth(torch.full((SIZE, SIZE), 3.0))
    origins, directions, per_unit_z = _ray_along_pixel(source, 8, 8)
    surface = 2.0 * per_unit_z
    rendered = torch.tensor([[surface - 0.3]])
    banded, _ = measured_surface_distance(origins, directions, rendered, source, SurfaceSearch())
    meshed, found = measured_surface_distance(origins, directions, rendered, source, SurfaceSearch(mesh_span=0.03))
    assert banded.item() < surface - SurfaceSearch.step / 2  # the band's first candidate, in front of the surface
    assert found.all() and meshed.item() == pytest.approx(surface, abs=1e-4)


def test_the_best_match_is_taken_within_the_nearest_run_of_candidates_only():
    candidate = torch.tensor([[[False, True, True, False, True, True]]])
    mismatch = torch.tensor([[[0.0, 0.5, 0.4, 0.0, 0.1, 0.0]]])
    first = candidate.to(torch.uint8).argmax(dim=-1, keepdim=True)
    assert _best_in_first_run(candidate, mismatch, first).item() == 2


def test_the_measured_box_spans_the_measured_points_of_the_real_views_only():
    """A flat measured surface (z-depth 3): its box is spanned by the corner pixels' points; a column
    without measurement and a padded view with a far surface count for nothing."""
    depth = torch.full((SIZE, SIZE), 3.0)
    depth[:, -1] = float("nan")
    source = random_source(1, 2, SIZE, SIZE)
    source = dataclasses.replace(source, depth=torch.stack([depth, torch.full((SIZE, SIZE), 50.0)])[None],
                                 view_mask=torch.tensor([[True, False]]))
    corners = torch.cat([_points_through_pixel(source, row, col, torch.tensor([3.0])) for row in (0, SIZE - 1) for col in (0, SIZE - 2)], dim=1)
    low, high = measured_bounds(source)
    torch.testing.assert_close(low, corners.amin(dim=1), atol=1e-4, rtol=0)
    torch.testing.assert_close(high, corners.amax(dim=1), atol=1e-4, rtol=0)
    centre = (low + high) / 2
    outside = torch.stack([centre, high + 0.05, high + 0.2, low - 0.2], dim=1)  # [1, 4, 3]
    assert beyond_measured(outside, source, margin=0.1)[0].tolist() == [False, False, True, True]
    nothing = dataclasses.replace(source, depth=torch.full_like(source.depth, float("nan")))
    assert not beyond_measured(outside, nothing, margin=0.1).any()


def _rendered_with_option(plain: SlotLifter, measured, **decoder_options):
    """View 0 of `measured` rendered by `plain` (eval mode) and by its twin with `decoder_options` set, which must
    render the same depth, opacity and slot probabilities -> rays, both renders, the probe's colours [4 or 8] and
    [1, R] whether the default search finds a measured surface on each ray."""
    twin = SlotLifter(dataclasses.replace(plain.config, decoder=dataclasses.replace(plain.config.decoder, **decoder_options))).eval()
    twin.load_state_dict(plain.state_dict())
    rays = rays_of_view(measured, 0)
    with torch.no_grad():
        encoding = plain.encode_scene(measured)
        before = plain.render_rays(encoding, rays)
        after = twin.render_rays(twin.encode_scene(measured), rays)
        probe = plain._probe_colours(plain.decoder, encoding, rays, None, None, None)[0]
        _, found = measured_surface_distance(rays.origins, rays.directions, before.depth, measured, SurfaceSearch(), best_match=True)
    for name in ("depth", "opacity", "slot_probs"):
        torch.testing.assert_close(getattr(after, name), getattr(before, name))
    return rays, before, after, probe, found


def test_backdrop_beyond_measured_paints_the_probe_colour_only_past_the_box_where_no_surface_is_found():
    """decoder.backdrop_beyond_measured: rays with no measured surface near their rendered depth whose
    rendered surface lies outside the measured box take the backdrop probe's colour (by its alpha); the
    others, and depth, opacity and slot probabilities, stay as without it."""
    torch.manual_seed(0)
    depth = torch.full((1, 2, 32, 32), 2.5)
    depth[:, :, :, 16:] = float("nan")  # half of each view measured nothing: the room past the table
    measured = dataclasses.replace(random_source(1, 2), depth=depth)
    plain = SlotLifter(tiny_config(beyond_paper=True, colour_blending=True, backdrop_grid=8)).eval()
    rays, before, after, probe, found = _rendered_with_option(plain, measured, backdrop_beyond_measured=0.0)
    past = ~found & beyond_measured(rays.origins + rays.directions * before.depth[..., None], measured, 0.0)
    assert past.any() and not past.all() and probe[3] > 0.1  # both branches below are exercised, and the paint shows
    torch.testing.assert_close(after.rgb[~past], before.rgb[~past])
    torch.testing.assert_close(after.rgb[past], torch.lerp(before.rgb[past], probe[:3].expand_as(before.rgb[past]), probe[3]))


def test_backdrop_beyond_measured_needs_the_probe_and_a_margin_of_zero_or_more():
    decoder = tiny_config(backdrop_grid=4).decoder
    with pytest.raises(ValueError, match="backdrop_beyond_measured"):
        dataclasses.replace(decoder, backdrop_beyond_measured=-0.1)
    with pytest.raises(ValueError, match="backdrop_grid"):
        dataclasses.replace(decoder, backdrop_grid=0, backdrop_beyond_measured=0.1)


def test_a_point_is_unseen_outside_every_image_or_behind_what_each_view_measured():
    depth = torch.full((SIZE, SIZE), 3.0)
    depth[:, :4] = 1.0  # an occluder in front of the left columns
    source = _one_view_with_depth(depth)
    z = torch.tensor([3.0, 2.0])
    assert unseen_by_sources(_points_through_pixel(source, 8, 8, z), source, margin=0.3)[0].tolist() == [False, False]
    assert unseen_by_sources(_points_through_pixel(source, 8, 1, z), source, margin=0.3)[0].tolist() == [True, True]
    assert unseen_by_sources(_points_through_pixel(source, 8, 1, torch.tensor([1.2])), source, margin=0.3)[0].item() is False
    assert unseen_by_sources(_points_through_pixel(source, 8, -30, z), source, margin=0.3)[0].all()  # outside the image


def test_unseen_surface_fill_paints_the_fill_colour_only_where_no_view_sees_the_rendered_surface():
    """decoder.unseen_surface_fill: rays with no measured surface found whose rendered surface every source view
    has behind a measured occluder take the unseen fill's colour (by its alpha, fading at the far bound); the
    others, and depth, opacity and slot probabilities, stay as without it."""
    torch.manual_seed(0)
    depth = torch.full((1, 2, 32, 32), 2.5)
    depth[:, :, :, :12] = 0.3  # each view measured something close in front of its left columns
    measured = dataclasses.replace(random_source(1, 2), depth=depth)
    config = tiny_config(beyond_paper=True, colour_blending=True, backdrop_grid=8, unseen_fill=True)
    plain = SlotLifter(dataclasses.replace(config, decoder=dataclasses.replace(config.decoder, occlusion_margin=0.3))).eval()
    rays, before, after, probe, found = _rendered_with_option(plain, measured, unseen_surface_fill=True)
    unseen = ~found & unseen_by_sources(rays.origins + rays.directions * before.depth[..., None], measured, 0.3)
    assert unseen.any() and not unseen.all() and probe[7] > 0.1
    torch.testing.assert_close(after.rgb[~unseen], before.rgb[~unseen])
    share = ((1.0 - beyond_far_weight(before.depth, rays.far)) * probe[7])[unseen][:, None]
    torch.testing.assert_close(after.rgb[unseen], torch.lerp(before.rgb[unseen], probe[4:7].expand_as(before.rgb[unseen]), share))
    with pytest.raises(ValueError, match="unseen_surface_fill"):
        dataclasses.replace(plain.config.decoder, occlusion_margin=None, unseen_surface_fill=True)


def test_the_mean_source_colour_averages_only_the_views_whose_measured_depth_agrees():
    """Two views of one flat colour each, both looking along +z at a point of z-depth 3: a view
    counts when it measured 3 there (within the tolerance), not when it measured 2 (an occluder) or nothing."""
    source = random_source(1, 2, SIZE, SIZE)
    source = dataclasses.replace(source, cam_to_world=source.cam_to_world[:, :1].expand(-1, 2, -1, -1).clone(),
                                 intrinsics=source.intrinsics[:, :1].expand(-1, 2, -1, -1).clone(),
                                 images=torch.stack([torch.full((3, SIZE, SIZE), 0.2), torch.full((3, SIZE, SIZE), 0.6)])[None])
    point = _points_through_pixel(source, 8, 8, torch.tensor([3.0]))
    cases = {(3.0, 3.0): 0.4, (3.0, 2.0): 0.2, (2.0, 3.01): 0.6}
    for (first, second), expected in cases.items():
        depth = torch.stack([torch.full((SIZE, SIZE), first), torch.full((SIZE, SIZE), second)])[None]
        colour, seen = mean_source_colour(point, dataclasses.replace(source, depth=depth), tolerance=0.05)
        assert seen.item()
        torch.testing.assert_close(colour[0, 0], torch.full((3,), expected))
    nothing = dataclasses.replace(source, depth=torch.full((1, 2, SIZE, SIZE), float("nan")))
    assert not mean_source_colour(point, nothing, tolerance=0.05)[1].any()


def test_the_view_weighting_favours_the_view_that_looks_along_the_ray():
    """decoder.surface_source_view_weighting: two ring cameras of flat colours 0.2 and 0.6 both measure the point at
    the ring's centre; the ray runs along the second camera's line of sight, so it weighs 1 and the first exp(k (c - 1)):
    0 gives the plain mean, a large k the second view's colour."""
    source = random_source(1, 2, SIZE, SIZE)
    source = dataclasses.replace(source, images=torch.stack([torch.full((3, SIZE, SIZE), 0.2), torch.full((3, SIZE, SIZE), 0.6)])[None])
    point = torch.zeros(1, 1, 3)
    _, z = project_points(point, source.intrinsics, source.cam_to_world)  # [1, 2, 1]
    source = dataclasses.replace(source, depth=z[..., None].expand(-1, -1, SIZE, SIZE).clone())
    direction = torch.nn.functional.normalize(point - source.cam_to_world[:, 1, :3, 3][:, None], dim=-1)  # [1, 1, 3]
    first_cosine = (torch.nn.functional.normalize(point - source.cam_to_world[:, 0, :3, 3][:, None], dim=-1) * direction).sum()
    assert first_cosine < 0.99  # the two views look from apart
    for k in (0.0, 2.0, 200.0):
        colour, seen = mean_source_colour(point, source, 0.05, directions=direction, view_weighting=k)
        weight = torch.exp(k * (first_cosine - 1.0))
        assert seen.item()
        torch.testing.assert_close(colour[0, 0], torch.full((3,), ((0.2 * weight + 0.6) / (weight + 1)).item()))
    torch.testing.assert_close(colour[0, 0], torch.full((3,), 0.6))
    with pytest.raises(ValueError, match="directions"):
        mean_source_colour(point, source, 0.05, view_weighting=2.0)
    decoder = dataclasses.replace(tiny_config().decoder, surface_colour=True, surface_source_mean=0.5)
    with pytest.raises(ValueError, match="surface_source_view_weighting is a sharpness"):
        dataclasses.replace(decoder, surface_source_view_weighting=-1.0)
    with pytest.raises(ValueError, match="set surface_source_mean too"):
        dataclasses.replace(decoder, surface_source_mean=None, surface_source_view_weighting=2.0)


@pytest.mark.parametrize(("search", "view_weighting"), [(SurfaceSearch(), 0.0), (SurfaceSearch(tolerance=0.003, step=0.0025, depth_edge=0.1, refine=True), 0.0),
                                                       (SurfaceSearch(), 2.0)])
def test_surface_source_mean_mixes_the_found_rays_with_the_source_pixels_there_and_changes_nothing_else(search, view_weighting):
    """decoder.surface_source_mean: each ray whose measured surface the search (decoder.surface_search) found
    takes that share of the mean colour (weighed by decoder.surface_source_view_weighting along the ray) of the
    source pixels that see its surface point; the other rays, and depth, opacity and slot probabilities, stay as
    with surface_colour alone."""
    torch.manual_seed(0)
    measured = dataclasses.replace(random_source(1, 2), depth=torch.full((1, 2, 32, 32), 2.5))
    config = tiny_config(beyond_paper=True, colour_blending=True)
    decoder = dataclasses.replace(config.decoder, surface_colour=True, surface_search=search)
    surface = SlotLifter(dataclasses.replace(config, decoder=decoder)).eval()
    mixing_decoder = dataclasses.replace(surface.config.decoder, surface_source_mean=0.3, surface_source_view_weighting=view_weighting)
    mixing = SlotLifter(dataclasses.replace(surface.config, decoder=mixing_decoder)).eval()
    mixing.load_state_dict(surface.state_dict())
    rays = rays_of_view(measured, 0)
    with torch.no_grad():
        before = surface.render_rays(surface.encode_scene(measured), rays)
        after = mixing.render_rays(mixing.encode_scene(measured), rays)
        distance, found = measured_surface_distance(rays.origins, rays.directions, before.depth, measured, search, best_match=True)
        points = rays.origins + rays.directions * distance[..., None]
        mean, seen = mean_source_colour(points, measured, search.agreement, search.depth_edge, rays.directions, view_weighting)
    mixed = found & seen
    assert mixed.any() and not mixed.all()  # both branches below are exercised
    for name in ("depth", "opacity", "slot_probs"):
        torch.testing.assert_close(getattr(after, name), getattr(before, name))
    torch.testing.assert_close(after.rgb[~mixed], before.rgb[~mixed])
    torch.testing.assert_close(after.rgb[mixed], torch.lerp(before.rgb[mixed], mean[mixed], 0.3))


def test_surface_source_mean_needs_surface_colour_and_a_share_in_0_1():
    decoder = dataclasses.replace(tiny_config().decoder, surface_colour=True)
    for share in (0.0, 1.5):
        with pytest.raises(ValueError, match="surface_source_mean"):
            dataclasses.replace(decoder, surface_source_mean=share)
    with pytest.raises(ValueError, match="surface_colour"):
        dataclasses.replace(decoder, surface_colour=False, surface_source_mean=0.3)


def test_a_search_setting_out_of_range_is_refused_by_name():
    for name in ("tolerance", "step", "depth_edge", "mesh_span"):
        with pytest.raises(ValueError, match=f"SurfaceSearch.{name}"):
            SurfaceSearch(**{name: 0.0})
