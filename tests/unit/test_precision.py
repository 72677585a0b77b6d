"""Precision choice: "auto" follows the hardware; bfloat16 really reaches the network."""

from __future__ import annotations

import pytest
import torch

from slotlifter_node import precision
from slotlifter_node.precision import autocast, compute_dtype

CPU = torch.device("cpu")


@pytest.mark.parametrize("native, expected", [(True, torch.bfloat16), (False, torch.float32)])
def test_auto_uses_bfloat16_only_where_the_cpu_has_it(monkeypatch, native, expected):
    monkeypatch.setattr(precision.torch.cpu, "_is_avx512_bf16_supported", lambda: native)
    assert compute_dtype("auto", CPU) == expected


def test_explicit_precisions_are_obeyed_and_unknown_ones_refused():
    assert compute_dtype("float32", CPU) == torch.float32
    assert compute_dtype("bfloat16", CPU) == torch.bfloat16
    with pytest.raises(ValueError, match="precision must be one of .*'fp16'"):
        compute_dtype("fp16", CPU)


@pytest.mark.parametrize("dtype", [torch.float32, torch.bfloat16])
def test_autocast_computes_matrix_products_in_the_chosen_dtype(dtype):
    layer = torch.nn.Linear(4, 3)
    with autocast(CPU, dtype):
        assert layer(torch.ones(2, 4)).dtype == dtype
