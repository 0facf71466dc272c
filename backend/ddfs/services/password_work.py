"""Where a server process checks passwords: argon2 on its own low-priority threads, a few at
a time, holding no database connection.

argon2id is slow on purpose (0.2-0.3 CPU s and 64 MiB per check here, on up to four
threads). Run in the request's thread pool with the request's session open, as it was, 120
sign-ins at once held the pool's connections (and, on SQLite, the write lock) for the whole
hash: 56 of them ended in 500s at the pool's timeout and other readers waited up to 41 s.
Now at most ``concurrency`` checks run at once per process, on threads at a lower CPU
priority (nice 10: reads and uploads come first), and a sign-in that cannot start its check
within ``wait_s`` is answered 503 with ``Retry-After`` instead of queueing without end.
"""

from __future__ import annotations

import asyncio
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, TypeVar

from ddfs.services.errors import ServiceError

T = TypeVar("T")
#: CPU priority of the checking threads (the threads argon2 starts inherit it).
NICE = 10
RETRY_AFTER_S = 5


class SignInBusy(ServiceError):
    status = 503
    title = "Too many sign-ins at once"


def _lower_priority() -> None:
    try:  # on Linux a thread is a task of its own: this lowers this thread only
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), NICE)
    except (AttributeError, OSError):  # not Linux, or not allowed: the bound on concurrency remains
        pass


class PasswordWork:
    def __init__(self, *, concurrency: int = 1, wait_s: float = 15.0):
        self.concurrency, self.wait_s = concurrency, wait_s
        self._loop: asyncio.AbstractEventLoop | None = None
        self._slots = asyncio.Semaphore(concurrency)  # replaced on the loop it is first used on
        self._pool = ThreadPoolExecutor(max_workers=concurrency, thread_name_prefix="password", initializer=_lower_priority)

    def _slots_here(self) -> asyncio.Semaphore:
        # A semaphore waits on the event loop it was first used on; a server has one loop, a
        # test client may start a new one per request.
        loop = asyncio.get_running_loop()
        if loop is not self._loop:
            self._loop, self._slots = loop, asyncio.Semaphore(self.concurrency)
        return self._slots

    async def run(self, check: Callable[[], T]) -> T:
        """``check()`` (an argon2 verification) on a checking thread, once one is free."""
        slots = self._slots_here()
        try:
            await asyncio.wait_for(slots.acquire(), timeout=self.wait_s)
        except asyncio.TimeoutError:
            raise SignInBusy(f"more sign-ins arrived than this server checks in {self.wait_s:g} s; try again in {RETRY_AFTER_S} s",
                             headers={"Retry-After": str(RETRY_AFTER_S)}) from None
        try:
            return await asyncio.get_running_loop().run_in_executor(self._pool, check)
        finally:
            slots.release()
