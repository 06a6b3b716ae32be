"""A job's memory (medirl.footprint): freed heap pages go back to the system."""

import platform

import numpy as np
import psutil
import pytest

from medirl import footprint


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="malloc_trim is glibc's; elsewhere the call does nothing")
def test_freed_heap_memory_goes_back_to_the_system():
    """Arrays of a few MB freed between small survivors stay in glibc's heap once its mmap threshold
    has risen (the forecast's chunks did this: 7.9 GB for 24 334 windows); release_freed_memory
    hands their pages back."""
    process = psutil.Process()
    rng = np.random.default_rng(0)
    freed_large = np.ones(4_000_000)  # 32 MB, mmapped; freeing it raises the mmap threshold to its size
    del freed_large
    arrays, survivors = [], []
    for _ in range(100):
        arrays.append(np.ones(int(rng.integers(125_000, 500_000))))  # 1-4 MB each, now from the heap
        survivors.append(np.ones(1000))
    held = sum(a.nbytes for a in arrays)
    del arrays
    before = process.memory_info().rss
    footprint.release_freed_memory()
    assert before - process.memory_info().rss > held / 2
