"""Metric code on hand-worked cases and against scikit-learn."""

import math

import numpy as np
import pytest
import torch
from sklearn.metrics import adjusted_rand_score

from slotlifter_node.training.metrics import (
    adjusted_rand_index,
    depth_error,
    foreground_ari,
    matched_miou,
    paired_difference,
    psnr,
    scene_average,
    ssim,
)


def test_psnr_hand_worked():
    target = torch.zeros(3, 4, 4)
    assert psnr(target + 0.1, target) == pytest.approx(20.0)
    assert psnr(target, target) == math.inf


def test_ssim_identical_and_constant_images():
    rng = torch.Generator().manual_seed(0)
    image = torch.rand(3, 16, 16, generator=rng)
    assert ssim(image, image) == pytest.approx(1.0)
    # constant images: only the luminance term is left, (2ab + C1) / (a^2 + b^2 + C1)
    a, b, c1 = 0.2, 0.6, 0.01**2
    expected = (2 * a * b + c1) / (a * a + b * b + c1)
    assert ssim(torch.full((3, 12, 12), a), torch.full((3, 12, 12), b)) == pytest.approx(expected)


def test_ssim_drops_with_noise():
    rng = torch.Generator().manual_seed(1)
    image = torch.rand(3, 32, 32, generator=rng)
    noisy = (image + 0.2 * torch.randn(3, 32, 32, generator=rng)).clamp(0, 1)
    assert ssim(noisy, image) < 0.9


def test_ari_hand_worked():
    # a relabelled identical partition is perfect; splitting one pair of a 4-pixel image:
    # true {0,0,1,1}, pred {0,0,1,2}: ARI = 4/7 / ... = 0.5714...? worked below from pair counts
    assert adjusted_rand_index(np.array([0, 0, 1, 1]), np.array([5, 5, 3, 3])) == 1.0
    # pairs (6): same in true: (0,1),(2,3); same in pred: (0,1). index = 1, expected = 2*1/6,
    # max = (2+1)/2 -> ARI = (1 - 1/3) / (1.5 - 1/3) = 4/7
    assert adjusted_rand_index(np.array([0, 0, 1, 1]), np.array([0, 0, 1, 2])) == pytest.approx(4 / 7)


@pytest.mark.parametrize("seed", range(6))
def test_ari_matches_sklearn(seed):
    rng = np.random.default_rng(seed)
    true = rng.integers(0, rng.integers(1, 6), size=(20, 20))
    pred = np.where(rng.random((20, 20)) < 0.7, true, rng.integers(0, 5, size=(20, 20)))
    assert adjusted_rand_index(true, pred) == pytest.approx(adjusted_rand_score(true.ravel(), pred.ravel()))


def test_ari_special_cases_match_sklearn():
    one_cluster = np.zeros(10, dtype=int)
    singletons = np.arange(10)
    for true, pred in [(one_cluster, one_cluster), (singletons, singletons), (one_cluster, singletons)]:
        assert adjusted_rand_index(true, pred) == pytest.approx(adjusted_rand_score(true, pred))


def test_foreground_ari_ignores_background_pixels():
    gt = np.array([[0, 0, 1, 1], [0, 0, 2, 2]])
    pred = np.array([[3, 1, 4, 4], [2, 0, 5, 5]])  # background pixels scrambled, objects right
    assert foreground_ari(gt, pred) == 1.0
    assert foreground_ari(np.zeros((2, 2)), pred[:, :2]) is None


def test_miou_hungarian_and_unmatched_objects():
    gt = np.array([[1, 1, 2, 2], [1, 1, 2, 2], [3, 3, 0, 0]])
    # slot 7 covers object 1 exactly; slot 8 covers objects 2 and 3 (IoU 4/6 with 2, 2/6 with 3)
    pred = np.array([[7, 7, 8, 8], [7, 7, 8, 8], [8, 8, 0, 0]])
    # Hungarian: 1<->7 (1.0), 2<->8 (4/6), 3<->0 (0/(2+2)=0) -> mean (1 + 2/3 + 0) / 3
    assert matched_miou(gt, pred) == pytest.approx((1 + 2 / 3) / 3)
    # one predicted segment for two objects: the other object is unmatched and scores 0
    assert matched_miou(np.array([1, 1, 2, 2]), np.array([4, 4, 4, 4])) == pytest.approx(0.5 / 2)


def test_scene_average_per_image_then_per_scene():
    assert scene_average([[1.0, 0.0, None], [0.5]]) == pytest.approx((0.5 + 0.5) / 2)
    assert scene_average([[None]]) is None


def test_depth_error_over_pixels_with_a_surface():
    truth = np.array([[1.0, 2.0], [np.nan, 4.0]])
    predicted = np.array([[1.5, 1.0], [9.0, 4.0]])
    assert depth_error(predicted, truth) == pytest.approx((0.5 + 1.0 + 0.0) / 3)  # the NaN pixel has no surface
    assert depth_error(predicted, truth, np.array([[False, True], [True, False]])) == pytest.approx(1.0)
    assert depth_error(predicted, truth, np.array([[False, False], [True, False]])) is None


def test_paired_difference_and_its_standard_error_over_the_shared_scenes():
    a = {"s1": 0.5, "s2": 0.6, "s3": 0.7, "only_a": 0.0}
    b = {"s1": 0.6, "s2": 0.9, "s3": 0.6}
    n, mean_a, mean_b, diff, error, higher = paired_difference(a, b)
    assert (n, higher) == (3, 2)
    assert mean_a == pytest.approx(0.6) and mean_b == pytest.approx(0.7)
    # differences 0.1, 0.3, -0.1: mean 0.1, sample sd 0.2, standard error 0.2 / sqrt(3)
    assert diff == pytest.approx(0.1) and error == pytest.approx(0.2 / math.sqrt(3))
