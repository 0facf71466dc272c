"""A child process of ``ddfs serve`` ends with the process that started it.

A server killed hard (SIGKILL, the OOM killer) cannot stop its children. A job process left
behind would hold its memory and its job; an HTTP worker left behind would keep the port open
and serve without the one job dispatcher, so that the next ``ddfs serve`` could not bind it.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

#: How often a child checks that the process that started it is still alive, s.
ORPHAN_CHECK_S = 1.0
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _exit_when_orphaned(parent_pid: int) -> None:
    # A spawned child blocked on a pipe it holds both ends of never sees end-of-file, so the
    # parent's death has to be looked for.
    while os.getppid() == parent_pid:
        time.sleep(ORPHAN_CHECK_S)
    os._exit(1)


def exit_with_parent(parent_pid: int, *, immediately: bool = False) -> None:
    """End this process once ``parent_pid`` (its parent) is gone: polled every
    :data:`ORPHAN_CHECK_S`, and with ``immediately`` also at once by the kernel on Linux
    (``PR_SET_PDEATHSIG``: SIGKILL when the parent *thread* that started this process ends, so
    only for children started from the parent's main thread)."""
    if immediately and sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent_pid:  # the parent died before we got here
        os._exit(1)
    threading.Thread(target=_exit_when_orphaned, args=(parent_pid,), name="ddfs-orphan-check", daemon=True).start()
