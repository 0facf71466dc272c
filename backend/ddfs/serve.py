"""``ddfs serve`` with several HTTP processes and one of everything else.

Python runs one request's Python code at a time per process (the GIL), so one process serves
about one core's worth of requests (~100 req/s, and p99 over a second under the 50 clients of
bench/bench_load.py). ``ddfs serve`` therefore starts as many HTTP worker processes as there
are cores, sharing the one listening socket (the kernel hands each new connection to one of
them), and keeps in its own process what must exist once per server:

* the migrations, run before any worker starts;
* the sweep of spool files left by a crash (a worker's own in-flight files are never touched:
  they carry its pid, see :mod:`ddfs.services.spool`);
* the embedded job engine with its one dispatcher (SQLite default): it alone claims jobs, so
  heartbeats, requeueing and "never run twice" are the single-process rules unchanged; a
  worker that queues a job wakes it through a datagram (:class:`~ddfs.jobs.inprocess.RemoteWake`);
* the SQLite WAL checkpointer (SQLite's WAL is shared by all processes on the machine).

uvicorn's supervisor (:class:`uvicorn.supervisors.Multiprocess`) starts the workers, restarts
one that dies or stops answering its health check, and on SIGTERM or SIGINT stops them
gracefully before this process stops the job engine (a running job is queued again, as in a
single process). A SIGKILLed server cannot stop anything: the workers are then ended by the
kernel (``PR_SET_PDEATHSIG``, :mod:`ddfs.lifetime`) so that none keeps the port, and the job
processes by their orphan check; the next server takes their jobs as stalled.
"""

from __future__ import annotations

import os
import socket

from ddfs.allocator import keep_freed_memory
from ddfs.lifetime import exit_with_parent
from ddfs.logs import configure_logging
from ddfs.settings import Settings

# The app (FastAPI, every job kind, scipy) is imported inside the functions: a worker unpickles
# its factory, and so imports this module, before it can answer the supervisor's health check,
# and on a loaded 2-core machine importing the app took longer than the check waits.

#: Seconds a worker may take to answer the supervisor's health check before it is taken for
#: hung and replaced. uvicorn's default (5 s) is short for a 2-core machine under load, where
#: a worker's health thread can wait that long for the GIL behind a large request.
HEALTHCHECK_TIMEOUT_S = 30.0


def worker_count(asked: int) -> int:
    """``asked`` HTTP processes, or one per core this process may run on when 0."""
    if asked > 0:
        return asked
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class WorkerApp:
    """The app factory of one HTTP worker process (uvicorn calls it in the worker): the
    server's own settings, none of the once-per-server work.

    It reaches the worker pickled; unpickling it, the first thing the new process does, ties
    the worker's life to the server's, before the app's imports (a minute on a loaded 2-core
    machine, during which a SIGKILLed server would otherwise leave the worker running)."""

    def __init__(self, settings_json: str, job_wake_address: str | None, server_pid: int):
        self.settings_json, self.job_wake_address, self.server_pid = settings_json, job_wake_address, server_pid

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        exit_with_parent(self.server_pid, immediately=True)

    def __call__(self):
        from ddfs.app import create_app
        from ddfs.jobs.inprocess import RemoteWake

        settings = Settings.model_validate_json(self.settings_json)
        configure_logging(settings.log_level)
        if settings.keep_freed_memory:
            keep_freed_memory()
        return create_app(settings, background=False, job_wake=RemoteWake(self.job_wake_address) if self.job_wake_address else None,
                          warm=True)


def serve_workers(settings: Settings, engine, listener: socket.socket, *, workers: int) -> None:
    """Serve on ``listener`` with ``workers`` HTTP processes until SIGTERM or SIGINT; this
    process runs the once-per-server work meanwhile. The database is migrated already
    (``engine``: this process's SQLAlchemy engine)."""
    from uvicorn.supervisors import Multiprocess

    from ddfs.app import background_work
    from ddfs.http_limits import uvicorn_config
    from ddfs.jobs.inprocess import wake_address

    address = wake_address(os.getpid()) if settings.runs_jobs_in_server else None
    host, port = listener.getsockname()[:2]
    app_factory = WorkerApp(settings.model_dump_json(), address, os.getpid())
    config = uvicorn_config(app_factory, settings, factory=True, host=host, port=port, workers=workers,
                            timeout_worker_healthcheck=HEALTHCHECK_TIMEOUT_S)
    try:
        with background_work(settings, engine, wake_address=address):
            Multiprocess(config, sockets=[listener]).run()
    finally:
        engine.dispose()
