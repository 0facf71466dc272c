"""ddfs.allocator: the glibc thresholds are set in a fresh process, and importing ddfs sets nothing.

Read through glibc's own accounting (``mallinfo2``: blocks mapped on their own, free bytes kept
in the heap), which depends on the thresholds alone; the page faults they save depend on the
host (page size, transparent huge pages) and are measured by ``bench/bench_sweep.py``."""

import ctypes
import subprocess
import sys

import pytest

PROBE = """
import ctypes, sys
import numpy as np
import ddfs.science.dynamics  # importing must not change the allocator
from ddfs.allocator import keep_freed_memory

class Mallinfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks",
                                                "uordblks", "fordblks", "keepcost")]

libc = ctypes.CDLL(None)
libc.mallinfo2.restype = Mallinfo2
if sys.argv[1] == "kept":
    assert keep_freed_memory() is True
before = libc.mallinfo2()
blocks = [np.ones(250_000) for _ in range(7)]  # 7 x 2 MB, below the 4 MiB mmap threshold
alive = libc.mallinfo2()
del blocks
freed = libc.mallinfo2()
large = np.ones(3 * 2**20)  # 24 MiB: more than the freed heap holds, above the threshold
print(alive.hblks - before.hblks, freed.fordblks, libc.mallinfo2().hblks - freed.hblks)
"""


def _probe(mode: str) -> tuple[int, int, int]:
    out = subprocess.run([sys.executable, "-c", PROBE, mode], capture_output=True, text=True, check=True).stdout.split()
    return int(out[0]), int(out[1]), int(out[2])


def _has_mallinfo2() -> bool:
    try:
        return sys.platform.startswith("linux") and hasattr(ctypes.CDLL(None), "mallinfo2")
    except OSError:
        return False


@pytest.mark.skipif(not _has_mallinfo2(), reason="glibc >= 2.33 (mallinfo2)")
def test_keep_freed_memory_keeps_the_blocks_of_repeated_temporaries_in_the_heap():
    from ddfs.allocator import MMAP_THRESHOLD_BYTES, TRIM_THRESHOLD_BYTES

    # glibc's defaults (an mmap threshold of 128 KiB until a mapped block is freed): each 2 MB
    # temporary is a fresh mapping of its own, so importing ddfs set no threshold
    mapped, _, _ = _probe("default")
    assert mapped == 7
    # raised: the same blocks come from the heap, stay there once freed (14 MB, under the trim
    # threshold), and a block above the mmap threshold is still mapped on its own
    mapped, kept_free, large_mapped = _probe("kept")
    assert 7 * 2_000_000 < TRIM_THRESHOLD_BYTES and 2_000_000 < MMAP_THRESHOLD_BYTES < 3 * 2**23
    assert mapped == 0 and kept_free >= 7 * 2_000_000 and large_mapped == 1
