"""Allocator settings for DDFS Lab's long-running processes (server, workers, job processes).

Why: numpy takes its large temporaries from the C library's malloc. With glibc's defaults,
freed memory at the top of the heap goes back to the kernel as soon as a few MB are free, and
blocks above the (dynamic) mmap threshold are fresh mappings; either way the next request
touches new pages and pays one page fault per 4 kB. A 100 x 100 parameter sweep allocates and
frees about 7 MB of temporaries, which on the development machine meant some 1,600 faults
and 10.5 ms instead of 8 ms (``bench/bench_sweep.py`` prints both).

:func:`keep_freed_memory` raises the two thresholds once, at start-up, so that each malloc
arena keeps up to :data:`TRIM_THRESHOLD_BYTES` of freed heap for its next request (a sweep
of 10^4 points needs about 10 MB). glibc applies the trim threshold per arena and makes up to
8 arenas per core for a threaded process (the server's thread pool), so the number of arenas
is capped at :data:`MAX_ARENAS`: at most 4 x 16 MiB stay with the process. Blocks above
:data:`MMAP_THRESHOLD_BYTES` are still mapped and unmapped on their own, so a large upload's
buffers are returned to the system when it is done. Only the server's own processes call it
(``ddfs serve``, ``ddfs worker`` and the job processes); importing ddfs changes nothing.
"""

from __future__ import annotations

import ctypes
import sys

__all__ = ["TRIM_THRESHOLD_BYTES", "MMAP_THRESHOLD_BYTES", "MAX_ARENAS", "keep_freed_memory"]

#: Free heap each arena keeps instead of trimming it back to the kernel.
TRIM_THRESHOLD_BYTES = 16 * 1024 * 1024
#: Blocks at least this large are mapped on their own (and returned on free).
MMAP_THRESHOLD_BYTES = 4 * 1024 * 1024
#: Malloc arenas of the process (glibc's default is 8 per core for threaded programs).
MAX_ARENAS = 4

# glibc's mallopt() parameter numbers (malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_M_ARENA_MAX = -8


def keep_freed_memory() -> bool:
    """Set glibc's trim and mmap thresholds and its arena limit (see the module docstring).

    Returns
    -------
    bool
        True when all three were set; False on a C library without ``mallopt`` (macOS) or
        one that ignores it (musl returns 0), where nothing changes.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return all(mallopt(option, value) == 1 for option, value in (
        (_M_ARENA_MAX, MAX_ARENAS), (_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES), (_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)))
