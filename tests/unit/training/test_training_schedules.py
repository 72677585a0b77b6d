"""Annealed values at chosen steps (spec section 4)."""

import math

import pytest

from slotlifter_node.config import TrainConfig
from slotlifter_node.types import LocalityBox
from slotlifter_node.training.schedules import (
    background_box,
    cosine_anneal,
    learning_rate,
    lift_keep_ratio,
    schedule_at,
    slot_noise,
)


def test_learning_rate_warmup_decay_and_floor():
    base, warmup, half_life, floor = 5e-5, 10_000, 50_000, 0.02
    assert learning_rate(0, base, warmup, half_life, floor) == 0.0
    assert learning_rate(5_000, base, warmup, half_life, floor) == pytest.approx(base * 0.5 * 0.5 ** 0.1)
    assert learning_rate(10_000, base, warmup, half_life, floor) == pytest.approx(base * 0.5 ** 0.2)
    assert learning_rate(100_000, base, warmup, half_life, floor) == pytest.approx(base * 0.25)
    # 0.5 ** (t / 50k) = 0.02 at t = 50k * log2(50) ~ 282k: from there on the floor holds
    assert learning_rate(300_000, base, warmup, half_life, floor) == pytest.approx(base * floor)
    assert learning_rate(10**7, base, warmup, half_life, floor) == pytest.approx(base * floor)


def test_slot_noise_cosine_from_one_to_zero():
    assert slot_noise(0, 30_000) == 1.0
    assert slot_noise(15_000, 30_000) == pytest.approx(0.5)
    assert slot_noise(7_500, 30_000) == pytest.approx(0.5 * (1 + math.cos(math.pi / 4)))
    assert slot_noise(30_000, 30_000) == 0.0
    assert slot_noise(99_999, 30_000) == 0.0


def test_lift_keep_ratio_rises_from_one_percent_to_all():
    assert lift_keep_ratio(0, 30_000) == pytest.approx(0.01)
    assert lift_keep_ratio(15_000, 30_000) == pytest.approx(1 - 0.99 * 0.5)
    assert lift_keep_ratio(30_000, 30_000) == 1.0
    assert lift_keep_ratio(0, 30_000, start=0.2) == pytest.approx(0.2)


def test_locality_box_only_for_the_first_steps():
    assert background_box(0, 50_000, 0.64) == LocalityBox(0.64)
    assert background_box(49_999, 50_000, 0.64, floor=-0.3) == LocalityBox(0.64, floor=-0.3)
    assert background_box(50_000, 50_000, 0.64) is None


def test_zero_durations_mean_already_annealed():
    assert cosine_anneal(0, 1.0, 0.0, 0) == 0.0
    assert learning_rate(0, 1e-3, 0, 50_000, 0.02) == pytest.approx(1e-3)


def test_schedule_at_reads_the_train_config():
    config = TrainConfig(lr=1e-4, warmup_steps=100, lr_half_life=1000, slot_noise_steps=200, lift_anneal_steps=400, locality_steps=300, background_box=0.5)
    values = schedule_at(100, config)
    assert values.lr == pytest.approx(1e-4 * 0.5 ** 0.1)
    assert values.slot_noise == pytest.approx(0.5)
    assert values.lift_keep_ratio == pytest.approx(1 - 0.99 * 0.5 * (1 + math.cos(math.pi / 4)))
    assert values.background_box == LocalityBox(0.5)
    assert schedule_at(300, config).background_box is None
