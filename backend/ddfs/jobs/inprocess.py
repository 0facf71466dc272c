"""The embedded engine: a pool of worker processes inside ``ddfs serve`` (SQLite default).

Durability comes from the jobs table, not from the pool: a dispatcher thread hands queued
rows to the pool, and after a restart it finds the queued rows again, and the running ones
whose heartbeat stopped (their process died with the server), and runs them. CPU-heavy work
happens in the child processes, never on the API's event loop.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import socket
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from sqlalchemy.exc import DBAPIError

from ddfs.allocator import keep_freed_memory
from ddfs.jobs.runner import execute_job, stall_after_s
from ddfs.storage import jobs as repo
from ddfs.storage.database import make_engine, make_session_factory, session_scope

log = logging.getLogger("ddfs.jobs")

_child_factory = None


#: How often a job process checks that the server that started it is still alive, s.
ORPHAN_CHECK_S = 1.0


def _exit_when_orphaned(parent_pid: int) -> None:
    # A server killed hard (SIGKILL, the OOM killer) cannot stop its pool, and a spawned
    # worker blocked on its task queue would wait forever: it holds both ends of the queue's
    # pipe, so it never sees end-of-file. Its job, if any, is run again by the next server.
    while os.getppid() == parent_pid:
        time.sleep(ORPHAN_CHECK_S)
    os._exit(1)


def _child_init(database_url: str, keep_memory: bool, parent_pid: int) -> None:
    global _child_factory
    threading.Thread(target=_exit_when_orphaned, args=(parent_pid,), name="ddfs-orphan-check", daemon=True).start()
    if keep_memory:
        keep_freed_memory()
    _child_factory = make_session_factory(make_engine(database_url))


def _child_run(job_id: int, worker_id: str, heartbeat_s: float) -> str:
    return execute_job(_child_factory, job_id, worker_id=worker_id, heartbeat_s=heartbeat_s).status


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Cancel what is queued and end the pool's processes, running jobs included.

    ``shutdown(wait=False)`` alone leaves a busy worker running after the server has gone;
    Python 3.14 has ``terminate_workers()``, before it the processes are the pool's private
    ``_processes``.
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=5)


class InProcessEngine:
    def __init__(self, database_url: str, *, factory, workers: int, heartbeat_s: float, poll_s: float = 0.5,
                 keep_freed_memory: bool = False):
        """``factory``: the server's session factory (its one engine) for the dispatcher;
        ``database_url`` is for the job processes, which build their own."""
        self.database_url = database_url
        self.keep_freed_memory = keep_freed_memory  # in the job processes (ddfs.allocator)
        self.workers = max(1, workers)
        self.heartbeat_s = heartbeat_s
        self.stale_after_s = stall_after_s(heartbeat_s)
        self.poll_s = poll_s
        self.factory = factory
        self.worker_id = f"{socket.gethostname()}:{os.getpid()}:serve"
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._inflight: dict[int, Future] = {}
        self._pool: ProcessPoolExecutor | None = None
        self._thread: threading.Thread | None = None

    def _new_pool(self) -> ProcessPoolExecutor:
        # spawn, not fork: the server has threads (and an event loop) that must not be copied.
        ctx = multiprocessing.get_context("spawn")
        return ProcessPoolExecutor(self.workers, mp_context=ctx, initializer=_child_init,
                                   initargs=(self.database_url, self.keep_freed_memory, os.getpid()))

    def start(self) -> None:
        self._pool = self._new_pool()
        self._thread = threading.Thread(target=self._loop, name="ddfs-dispatcher", daemon=True)
        self._thread.start()

    def notify(self) -> None:
        """A job was queued: look now rather than at the next poll."""
        self._wake.set()

    def stop(self) -> None:
        """Stop dispatching and end the job processes now.

        A job still running is cut off and queued again, its attempt not counted: the next
        server runs it from the start (the jobs table, not the pool, is what is durable).
        Waiting for it instead could hold a restart for as long as the longest job. Should
        the database be unreachable here, the job is taken again as stalled (one attempt).
        """
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
        if self._pool is not None:
            _terminate(self._pool)
        if self._inflight:
            try:
                with session_scope(self.factory, write=True) as s:
                    repo.release(s, list(self._inflight), worker_id=self.worker_id)
            except DBAPIError as exc:
                log.warning("could not queue the cut-off jobs again (%s); they will be taken as stalled",
                            str(exc).splitlines()[0])
            self._inflight.clear()

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self._dispatch()
            except DBAPIError as exc:
                log.warning("job dispatcher cannot reach the database (%s); retrying", str(exc).splitlines()[0])
            except Exception:  # the dispatcher must outlive any single bad poll
                log.exception("job dispatcher error")
            self._wake.wait(self.poll_s)
            self._wake.clear()

    def _dispatch(self) -> None:
        self._inflight = {k: f for k, f in self._inflight.items() if not f.done()}
        free = self.workers - len(self._inflight)
        if free <= 0:
            return
        with session_scope(self.factory, write=True) as s:
            repo.settle_abandoned(s, stale_after_s=self.stale_after_s)
            ids = repo.stalled_ids(s, stale_after_s=self.stale_after_s, exclude=list(self._inflight))
            ids += repo.queued_ids(s, limit=free, exclude=list(self._inflight) + ids)
        for job_id in ids[:free]:
            try:
                self._inflight[job_id] = self._pool.submit(_child_run, job_id, self.worker_id, self.heartbeat_s)
            except BrokenProcessPool:
                # A child died hard (OOM killer, SIGKILL): the pool is unusable. Start a new
                # one; the dead child's job has a stale heartbeat and is claimed again.
                log.warning("job worker process died; starting a new pool")
                _terminate(self._pool)
                self._pool = self._new_pool()
                self._inflight.clear()
                return
