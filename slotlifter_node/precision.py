"""Which float type the network computes in: full precision, or bfloat16 where the hardware has it.

bfloat16 autocast halves the memory traffic of every matrix product; it pays only where the
hardware multiplies bf16 natively (CUDA GPUs from Ampere on; x86 CPUs with AVX512-BF16 or AMX,
such as Sapphire Rapids), so "auto" uses it only there (no other hardware was measured).
"""

from __future__ import annotations

import contextlib

import torch

PRECISIONS = ("auto", "float32", "bfloat16")


def native_bfloat16(device: torch.device) -> bool:
    """Does `device` multiply bf16 matrices in hardware?"""
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    # torch has no public query for this; the private one is what its own CPU autocast tests use
    return device.type == "cpu" and bool(torch.cpu._is_avx512_bf16_supported())


def compute_dtype(precision: str, device: torch.device) -> torch.dtype:
    """The dtype for one of `PRECISIONS` on `device` ("auto": bfloat16 where native, else float32)."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    if precision == "auto":
        return torch.bfloat16 if native_bfloat16(device) else torch.float32
    return torch.bfloat16 if precision == "bfloat16" else torch.float32


def autocast(device: torch.device, dtype: torch.dtype):
    """A context computing matrix products in `dtype` on `device` (float32: no autocast at all)."""
    if dtype == torch.float32:
        return contextlib.nullcontext()
    return torch.autocast(device.type, dtype=dtype)
