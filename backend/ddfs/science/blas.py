"""One BLAS thread while closed-loop simulations, or the identification's many small solves, run.

A simulation's set-up makes many small BLAS and LAPACK calls (the plant's matrix exponential,
eigenproblems, least squares on matrices of at most 16 x 16). A multi-threaded OpenBLAS wakes
its worker threads for them and lets them spin afterwards: on a busy machine each call then
waits for a thread to be scheduled (a 16 x 16 expm took 10-30 ms instead of 20 us), and in a
grid study the spinning workers take the cores from the other simulations. Studies are
parallel over runs instead (:mod:`ddfs.science.control.studies`). The modal extraction is the
same kind of work (eighty 160 x 160 solves and eigenproblems per diagram, hundreds of small least
squares): on a loaded two-core host a 160 x 160 solve took 21 ms with two threads, 0.5 ms with one.

The limit is process-wide (BLAS has no per-thread setting), so it is counted: the first of
nested or concurrent users sets it, the last restores the previous limits.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager

__all__ = ["single_threaded_blas"]

_lock = threading.Lock()
_users = 0
_limiter = None
_controller = None


@contextmanager
def single_threaded_blas():
    """Run the block with one BLAS thread (module docstring)."""
    global _users, _limiter, _controller
    with _lock:
        if _users == 0:
            if _controller is None:  # finds the BLAS libraries loaded by then (numpy's, scipy's)
                try:
                    from threadpoolctl import ThreadpoolController
                except ImportError:  # an environment installed before the dependency: run unlimited
                    _controller = False
                else:
                    _controller = ThreadpoolController()
            _limiter = _controller.limit(limits=1, user_api="blas") if _controller else None
        _users += 1
    try:
        yield
    finally:
        with _lock:
            _users -= 1
            if _users == 0 and _limiter is not None:
                _limiter.restore_original_limits()
                _limiter = None
