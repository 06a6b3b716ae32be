"""A job's memory (medirl.footprint): freed heap pages go back to the system."""

import platform
import subprocess
import sys

import pytest

# In a fresh process (a test run's own heap is in whatever state its earlier tests left it): arrays
# of a few MB, freed between small survivors once freeing a 32 MB array has raised glibc's mmap
# threshold, stay in the heap (the forecast's chunks did this: 7.9 GB for 24 334 windows); prints
# the MB they held and the MB the resident set then shrinks by.
SCENARIO = """
import sys
import numpy as np, psutil
from medirl import footprint
process, rng = psutil.Process(), np.random.default_rng(0)
freed_large = np.ones(4_000_000)
del freed_large
arrays, survivors = [], []
for _ in range(100):
    arrays.append(np.ones(int(rng.integers(125_000, 500_000))))
    survivors.append(np.ones(1000))
held = sum(a.nbytes for a in arrays)
del arrays
before = process.memory_info().rss
if sys.argv[1] == "release":
    footprint.release_freed_memory()
print(held / 2**20, (before - process.memory_info().rss) / 2**20)
"""


def _released_mb(call: str) -> tuple[float, float]:
    out = subprocess.run([sys.executable, "-c", SCENARIO, call], capture_output=True, text=True, check=True).stdout
    held, released = map(float, out.split())
    return held, released


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="malloc_trim is glibc's; elsewhere the call does nothing")
def test_freed_heap_memory_goes_back_to_the_system():
    held, kept = _released_mb("keep")
    assert kept < held / 4  # without the call the freed pages stay resident
    held, released = _released_mb("release")
    assert released > held / 2


# In a fresh process: where glibc puts a 64 MB array (mallinfo2: bytes in mapped blocks, the array's own
# beyond those the imports mapped; free bytes in the heap) and whether the heap keeps it once freed, with
# or without reuse_freed_memory, or allocated within mapped_allocations after it.
REUSE = """
import contextlib, ctypes, sys
import numpy as np
from medirl import footprint

class MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                       "fsmblks", "uordblks", "fordblks", "keepcost")]

libc = ctypes.CDLL("libc.so.6")
libc.mallinfo2.restype = MallInfo2
if sys.argv[1] in ("reuse", "reuse_mapped"):
    assert footprint.reuse_freed_memory()
already = libc.mallinfo2().hblkhd
with footprint.mapped_allocations() if sys.argv[1] == "reuse_mapped" else contextlib.nullcontext():
    array = np.ones(8_000_000)
mapped = libc.mallinfo2().hblkhd - already
del array
free_in_heap = libc.mallinfo2().fordblks
if sys.argv[1] == "reuse_mapped":  # after the block, from the heap again
    again = np.ones(8_000_000)
    assert libc.mallinfo2().hblkhd - already < 2**20
print(mapped / 2**20, free_in_heap / 2**20)
"""


def _placement_mb(call: str) -> tuple[float, float]:
    out = subprocess.run([sys.executable, "-c", REUSE, call], capture_output=True, text=True, check=True).stdout
    mapped, free_in_heap = map(float, out.split())
    return mapped, free_in_heap


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc" or tuple(map(int, platform.libc_ver()[1].split("."))) < (2, 33),
                    reason="mallopt is glibc's (and mallinfo2, which reads the heap, glibc 2.33's)")
def test_freed_large_arrays_stay_in_the_heap_for_reuse():
    mapped, free_in_heap = _placement_mb("map")
    assert mapped >= 61 and free_in_heap < 61  # mapped on its own, unmapped when freed: the next one faults afresh
    mapped, free_in_heap = _placement_mb("reuse")
    assert mapped < 1 and free_in_heap >= 61  # from the heap, and kept there for the next array
    mapped, free_in_heap = _placement_mb("reuse_mapped")
    assert mapped >= 61 and free_in_heap < 61  # mapped again within the block, and gone with the array
