"""The allocator setting that keeps freed memory: it takes effect, and it steps aside when asked.

The allocator's state belongs to the process, so each case that measures it runs in a child."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest
import torch

from slotlifter_node.cpu_runtime import OPT_OUT_VARIABLE, configure_cpu_runtime, keep_freed_memory

glibc_only = pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")

# In a child: set the allocator up, then malloc, touch and free a block over glibc's largest
# dynamic mmap threshold (32 MB) twice, and print whether it was set up and the second block's
# page faults and pages.
_CHILD = """
import ctypes, resource
from slotlifter_node.cpu_runtime import keep_freed_memory
libc = ctypes.CDLL("libc.so.6")
libc.malloc.restype, libc.malloc.argtypes, libc.free.argtypes = ctypes.c_void_p, [ctypes.c_size_t], [ctypes.c_void_p]
size = 48 * 2**20
def faults():
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    block = libc.malloc(size)
    ctypes.memset(block, 1, size)
    libc.free(block)
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
was_set = keep_freed_memory()
faults()
print(was_set, faults(), size // resource.getpagesize())
"""


def _child(**env: str) -> tuple[str, int, int]:
    clean = {name: value for name, value in os.environ.items() if name != OPT_OUT_VARIABLE and not name.startswith("MALLOC_")}
    result = subprocess.run([sys.executable, "-c", _CHILD], env={**clean, **env}, capture_output=True, text=True, check=True)
    was_set, faults, pages = result.stdout.split()
    return was_set, int(faults), int(pages)


@glibc_only
def test_freed_memory_is_reused_without_page_faults():
    was_set, faults, pages = _child()
    assert was_set == "True"
    assert faults < pages // 10, f"{faults} page faults to reuse {pages} freed pages"


@glibc_only
def test_opt_out_leaves_glibc_returning_memory():
    was_set, faults, pages = _child(**{OPT_OUT_VARIABLE: "0"})
    assert was_set == "False"
    assert faults > pages * 0.9  # glibc mmaps the block afresh: what the setting saves


@glibc_only
@pytest.mark.parametrize("variable, value", [("MALLOC_ARENA_MAX", "2"), ("GLIBC_TUNABLES", "glibc.malloc.tcache_count=0")])
def test_user_malloc_settings_win(monkeypatch, variable, value):
    monkeypatch.setenv(variable, value)
    assert not keep_freed_memory()


def test_configure_flushes_denormals_on_this_thread():
    configure_cpu_runtime()
    tiny = torch.tensor([1e-39], dtype=torch.float32)  # a float32 denormal
    assert tiny.item() == 0.0
