import pytest
import torch

from slotlifter_node.perception.mask_refinement import (
    MaskRefinement,
    refine_probabilities,
)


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


@pytest.mark.parametrize("field, value", [("position_sigma", 0.0), ("colour_sigma", -0.1), ("weight", 0.0), ("iterations", 0)])
def test_settings_out_of_range_are_refused(field, value):
    with pytest.raises(ValueError, match=f"MaskRefinement.{field}"):
        MaskRefinement(**{field: value})
