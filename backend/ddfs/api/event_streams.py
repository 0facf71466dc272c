"""Job event streams (server-sent events) bounded per principal and cheap for everyone else.

A stream holds a connection for as long as its job runs, and it read the job from the database
every 0.5 s each: 300 streams from one viewer raised other readers' worst latency from 70 ms to
5.2 s. Now each user or token may hold ``max_per_principal`` streams per HTTP process (429
with ``Retry-After`` beyond, before any work; the job page falls back to polling), and all
streams of one job share one read of it per poll period (:class:`JobWatch`).
"""

from __future__ import annotations

import asyncio
import threading
import time
from typing import Callable

from starlette.concurrency import run_in_threadpool

from ddfs.services.access import Principal
from ddfs.services.errors import ServiceError

RETRY_AFTER_S = 10


class TooManyStreams(ServiceError):
    status = 429
    title = "Too many event streams"


class Slot:
    def __init__(self, streams: "EventStreams", key: tuple):
        self.streams, self.key, self.released = streams, key, False

    def release(self) -> None:
        """Give the slot back (idempotent: the stream's end and the response's end both call it)."""
        if not self.released:
            self.released = True
            self.streams._give_back(self.key)


class JobWatch:
    """The latest read of each watched job, shared by its streams: a read younger than
    ``max_age_s`` is handed out again, and one read at a time per job is in flight."""

    def __init__(self, *, max_age_s: float):
        self.max_age_s = max_age_s
        self._latest: dict[int, tuple[float, dict | None]] = {}
        self._reading: dict[int, asyncio.Future] = {}

    async def current(self, job_id: int, *, fetch: Callable[[], dict | None]) -> dict | None:
        seen = self._latest.get(job_id)
        if seen is not None and time.monotonic() - seen[0] < self.max_age_s:
            return seen[1]
        pending = self._reading.get(job_id)
        if pending is not None and pending.get_loop() is asyncio.get_running_loop():
            return await asyncio.shield(pending)
        future = self._reading[job_id] = asyncio.get_running_loop().create_future()
        try:
            job = await run_in_threadpool(fetch)
        except BaseException as exc:
            future.set_exception(exc)
            future.exception()  # retrieved: no "never retrieved" warning when nobody else waited
            raise
        finally:
            self._reading.pop(job_id, None)
        self._latest[job_id] = (time.monotonic(), job)
        if len(self._latest) > 10_000:  # jobs nobody watches any more
            self._latest.pop(next(iter(self._latest)))
        future.set_result(job)
        return job


class EventStreams:
    def __init__(self, *, max_per_principal: int, poll_s: float):
        self.max_per_principal = max_per_principal
        self.watch = JobWatch(max_age_s=poll_s * 0.9)
        self._open: dict[tuple, int] = {}
        self._lock = threading.Lock()

    @staticmethod
    def key(principal: Principal) -> tuple:
        return (principal.via, principal.user_id, principal.token_id, principal.name)

    def take(self, principal: Principal) -> Slot:
        key = self.key(principal)
        with self._lock:
            n = self._open.get(key, 0)
            if n >= self.max_per_principal:
                raise TooManyStreams(f"{n} job event streams are open for {principal.name} on this server process; at most "
                                     f"{self.max_per_principal} are (DDFS_MAX_STREAMS_PER_PRINCIPAL): close one, or poll "
                                     f"GET /api/v1/jobs/{{id}}", headers={"Retry-After": str(RETRY_AFTER_S)})
            self._open[key] = n + 1
        return Slot(self, key)

    def _give_back(self, key: tuple) -> None:
        with self._lock:
            n = self._open.get(key, 0) - 1
            if n > 0:
                self._open[key] = n
            else:
                self._open.pop(key, None)

    def open_for(self, principal: Principal) -> int:
        return self._open.get(self.key(principal), 0)
