import numpy as np
import pytest
import torch

from slotlifter_node.geometry.camera import look_at
from slotlifter_node.model.measured_depth import measured_surface_distance
from slotlifter_node.perception.mask_refinement import (
    MaskRefinement,
    fuse_probabilities,
    probabilities_seen_from_sources,
    probabilities_seen_on_measured_surfaces,
    refine_probabilities,
)
from slotlifter_node.types import SourceViews


def _two_colour_view(edge: int, blurred_edge: int, size: int = 24) -> tuple[torch.Tensor, torch.Tensor]:
    """A red left part and a blue right part split at column `edge`; probabilities of slot 1
    ramp from 0.2 to 0.8 across four columns centred on `blurred_edge`, as a render blurs them."""
    image = torch.zeros(1, 3, size, size)
    image[0, 0, :, :edge] = 1.0
    image[0, 2, :, edge:] = 1.0
    columns = torch.arange(size, dtype=torch.float32)
    right = (0.5 + 0.15 * (columns - blurred_edge + 0.5)).clamp(0.2, 0.8).expand(size, size)
    probs = torch.stack([1 - right, right])[None]
    return probs, image


def test_a_boundary_rendered_off_the_colour_edge_moves_onto_it():
    probs, image = _two_colour_view(edge=12, blurred_edge=14)
    assert (probs[0].argmax(0)[:, 12:14] == 0).all()  # the render puts the edge two columns too far right
    refined = refine_probabilities(probs, image, MaskRefinement()).argmax(1)[0]
    assert (refined[:, :12] == 0).all() and (refined[:, 12:] == 1).all()


def test_without_an_edge_in_the_image_a_confident_partition_is_kept():
    probs, _ = _two_colour_view(edge=12, blurred_edge=12)
    confident = torch.where(probs > 0.5, 0.9, 0.1)
    refined = refine_probabilities(confident, torch.full((1, 3, 24, 24), 0.5), MaskRefinement())
    assert torch.equal(refined.argmax(1), confident.argmax(1))


def test_refined_probabilities_are_distributions_of_the_same_shape():
    probs = torch.softmax(torch.randn(2, 5, 9, 7), dim=1)
    refined = refine_probabilities(probs, torch.rand(2, 3, 9, 7), MaskRefinement(position_sigma=1.0, iterations=2))
    assert refined.shape == probs.shape
    assert torch.allclose(refined.sum(1), torch.ones(2, 9, 7))


def test_a_weak_pairwise_term_changes_almost_nothing():
    probs = torch.softmax(3 * torch.randn(1, 4, 16, 16), dim=1)
    refined = refine_probabilities(probs, torch.rand(1, 3, 16, 16), MaskRefinement(weight=1e-4))
    assert torch.allclose(refined, probs, atol=1e-3)


def test_mismatched_views_or_pixels_are_refused():
    with pytest.raises(ValueError, match=r"probabilities \(1, 3, 8, 8\) and image \(1, 3, 8, 9\)"):
        refine_probabilities(torch.full((1, 3, 8, 8), 1 / 3), torch.zeros(1, 3, 8, 9), MaskRefinement())


@pytest.mark.parametrize(
    "field, value",
    [("position_sigma", 0.0), ("colour_sigma", -0.1), ("weight", 0.0), ("iterations", 0), ("surface_window", 0.0), ("surface_tolerance", -0.01), ("surface_step", 0.0)],
)
def test_settings_out_of_range_are_refused(field, value):
    with pytest.raises(ValueError, match=f"MaskRefinement.{field}"):
        MaskRefinement(**{field: value})


def _two_cameras_on_the_origin(size: int = 16) -> SourceViews:
    """Two cameras 2 units from the origin, on the x and y axes, both looking at it."""
    poses = torch.tensor(np.stack([look_at(np.array(eye), np.zeros(3)) for eye in ([2.0, 0, 0], [0, 2.0, 0])]), dtype=torch.float32)
    intrinsics = torch.tensor([[20.0, 0, size / 2], [0, 20.0, size / 2], [0, 0, 1]]).expand(2, 3, 3)
    return SourceViews(torch.zeros(1, 2, 3, size, size), intrinsics[None].clone(), poses[None], torch.ones(1, 2, dtype=torch.bool))


def test_a_point_takes_the_masks_of_the_views_that_see_it_and_not_of_those_that_see_an_occluder():
    source = _two_cameras_on_the_origin()
    probs = torch.zeros(1, 2, 3, 16, 16)
    probs[0, 0, 1] = 1.0  # camera 0 says slot 1 everywhere
    probs[0, 1, 2] = 1.0  # camera 1 says slot 2 everywhere
    distance = torch.stack([torch.full((16, 16), 2.0), torch.full((16, 16), 1.0)])[None]  # camera 1 sees something 1 unit in front
    points = torch.tensor([[[0.0, 0.0, 0.0], [0.0, 0.0, 5.0]]])  # the origin; a point outside both images
    seen, seen_mask = probabilities_seen_from_sources(points, source, probs, distance, tolerance=0.1)
    assert seen_mask.tolist() == [[True, False]]
    assert torch.allclose(seen[0, 0], torch.tensor([0.0, 1.0, 0.0]))
    both, _ = probabilities_seen_from_sources(points, source, probs, distance, tolerance=1.5)  # now camera 1 agrees too
    assert torch.allclose(both[0, 0], torch.tensor([0.0, 0.5, 0.5]))


def test_fusing_multiplies_where_seen_and_keeps_the_own_probabilities_elsewhere():
    own = torch.tensor([[0.6, 0.4], [0.6, 0.4], [1.0, 0.0]])
    seen = torch.tensor([[0.1, 0.9], [0.1, 0.9], [0.0, 1.0]])
    fused = fuse_probabilities(own, seen, torch.tensor([True, False, True]))
    assert fused.argmax(dim=-1).tolist() == [1, 0, 0]  # agreed; not seen; a complete disagreement keeps the own slot's floor share
    assert torch.allclose(fused.sum(dim=-1), torch.ones(3))
    assert torch.equal(fused[1], own[1])


def _measuring(source: SourceViews, depth_0: float, depth_1: float) -> SourceViews:
    """`source` with flat measured z-depth maps (NaN: that camera measured nothing)."""
    size = source.images.shape[-1]
    depth = torch.stack([torch.full((size, size), depth_0), torch.full((size, size), depth_1)])[None]
    return SourceViews(source.images, source.intrinsics, source.cam_to_world, source.view_mask, depth)


def _ray_along_minus_x() -> tuple[torch.Tensor, torch.Tensor]:
    """One ray from (1.5, 0.3, 0) along -x: camera 0 (at x = 2, looking along -x) sees its point at
    distance t at z-depth 0.5 + t."""
    return torch.tensor([[[1.5, 0.3, 0.0]]]), torch.tensor([[[-1.0, 0.0, 0.0]]])


def test_the_measured_surface_replaces_a_rendered_depth_that_falls_short_of_it():
    origins, directions = _ray_along_minus_x()
    source = _measuring(_two_cameras_on_the_origin(), 2.0, float("nan"))  # camera 0 measured the plane x = 0
    distance, found = measured_surface_distance(origins, directions, torch.tensor([[1.3]]), source, MaskRefinement().surface_search)
    assert found.tolist() == [[True]]
    assert abs(distance.item() - 1.5) < MaskRefinement().surface_tolerance  # on the plane, not at the rendered 1.3


def test_the_nearest_measured_surface_no_view_sees_through_is_taken():
    origins, directions = _ray_along_minus_x()
    # camera 1 measured the plane y = 0.3, in which the whole ray lies; camera 0 sees through its
    # points nearer than x = margin (its surface at x = 0 less the free-space margin)
    source = _measuring(_two_cameras_on_the_origin(), 2.0, 1.7)
    refinement = MaskRefinement()
    distance, found = measured_surface_distance(origins, directions, torch.tensor([[1.3]]), source, refinement.surface_search)
    assert found.tolist() == [[True]]
    first_unseen_through = 1.5 - refinement.free_space_margin
    assert first_unseen_through - 1e-4 <= distance.item() <= first_unseen_through + refinement.surface_step + 1e-4


def test_without_a_measured_surface_near_the_ray_the_rendered_depth_is_kept():
    origins, directions = _ray_along_minus_x()
    source = _measuring(_two_cameras_on_the_origin(), 4.0, float("nan"))  # camera 0's surface lies 2 units past the render
    distance, found = measured_surface_distance(origins, directions, torch.tensor([[1.3]]), source, MaskRefinement().surface_search)
    assert found.tolist() == [[False]] and distance.item() == pytest.approx(1.3)


def test_a_point_takes_the_masks_of_the_views_that_measured_a_surface_there():
    probs = torch.zeros(1, 2, 3, 16, 16)
    probs[0, 0, 1] = 1.0
    probs[0, 1, 2] = 1.0
    origin = torch.zeros(1, 1, 3)
    # camera 0 measured the origin's plane, camera 1 a surface 1 unit in front of it
    seen, seen_mask = probabilities_seen_on_measured_surfaces(origin, _measuring(_two_cameras_on_the_origin(), 2.0, 1.0), probs, tolerance=0.02)
    assert seen_mask.tolist() == [[True]] and torch.allclose(seen[0, 0], torch.tensor([0.0, 1.0, 0.0]))
    _, nobody = probabilities_seen_on_measured_surfaces(origin, _measuring(_two_cameras_on_the_origin(), float("nan"), 1.0), probs, tolerance=0.02)
    assert nobody.tolist() == [[False]]


def test_the_search_in_chunks_of_rays_finds_what_it_finds_at_once():
    origins, directions = _ray_along_minus_x()
    origins = origins + torch.tensor([[[0.0, 0.0, 0.05]], [[0.0, 0.0, -0.05]], [[0.0, 0.0, 0.0]]]).reshape(1, 3, 3)
    directions = directions.expand(1, 3, 3)
    rendered = torch.tensor([[1.3, 1.6, 3.0]])
    source = _measuring(_two_cameras_on_the_origin(), 2.0, float("nan"))
    whole = measured_surface_distance(origins, directions, rendered, source, MaskRefinement().surface_search)
    chunked = measured_surface_distance(origins, directions, rendered, source, MaskRefinement().surface_search, chunk_size=2)
    assert whole[1].tolist() == [[True, True, False]]  # the third ray's render lies 1.5 past the surface, beyond the window
    assert torch.equal(whole[0], chunked[0]) and torch.equal(whole[1], chunked[1])
