"""Process settings that decide whether the model runs at its speed on a CPU.

Two things, each measured on this project's 2-core machine:

- Denormal floats are flushed to zero: a training run slowed from 0.7 s to over 6 s a step once
  its values turned denormal.
- glibc's allocator keeps the memory a tensor frees. A chunk of rendered rays allocates and frees
  intermediates of tens to hundreds of MB; glibc serves each allocation over its mmap threshold
  (32 MB at most when left to itself) with fresh pages and hands them back to the kernel on free,
  so every chunk faults its memory in again. Rendering four 64x64 views at 64 samples a ray took
  10.7 million page faults and about twice as long as with the memory kept
  (`benchmarks/bench_allocator.py`; worse with two such processes side by side).
  Raising the mmap and trim thresholds keeps freed memory in the heap for the next chunk. The
  price: a process holds on to its peak memory until it exits, which every long job here
  reaches again at the next chunk or step.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import platform

import torch

# mallopt(3) parameters (malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_KEEP_BYTES = 2**31 - 1  # mallopt takes a C int: the largest threshold it can be given

OPT_OUT_VARIABLE = "SLOTLIFTER_KEEP_FREED_MEMORY"  # "0": leave glibc's allocator as it is

_allocator_keeps_memory: bool | None = None  # None: not configured yet in this process


def configure_cpu_runtime() -> bool:
    """Flush denormals on the calling thread (a per-thread setting: call it on the thread that
    runs the model) and, once a process, make glibc keep freed memory (`keep_freed_memory`).
    Returns whether glibc keeps freed memory in this process."""
    torch.set_flush_denormal(True)
    global _allocator_keeps_memory
    if _allocator_keeps_memory is None:
        _allocator_keeps_memory = keep_freed_memory()
    return _allocator_keeps_memory


def keep_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds. Returns whether they were set: not on other C
    libraries, not with SLOTLIFTER_KEEP_FREED_MEMORY=0, nor where the user tunes glibc's malloc
    already (MALLOC_*_ or GLIBC_TUNABLES), whose settings win."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    if os.environ.get(OPT_OUT_VARIABLE) == "0":
        return False
    if "GLIBC_TUNABLES" in os.environ or any(name.startswith("MALLOC_") for name in os.environ):
        return False
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    return bool(libc.mallopt(_M_MMAP_THRESHOLD, _KEEP_BYTES)) and bool(libc.mallopt(_M_TRIM_THRESHOLD, _KEEP_BYTES))
