"""The FastAPI application: REST API under /api/v1 and the pages.

``create_app`` builds everything from a :class:`~ddfs.settings.Settings`; it runs no migrations
(``ddfs serve`` does that as a start-up step) so importing or testing the app never changes a
database behind one's back.
"""

from __future__ import annotations

import logging
import threading
from contextlib import asynccontextmanager, contextmanager
from typing import Iterator

from fastapi import Depends, FastAPI
from sqlalchemy.engine import Engine
from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool

from ddfs import __version__
from ddfs.api import access, problems
from ddfs.api.routes import access as access_routes
from ddfs.api.routes import datasets, exports, health, imports, jobs, rigs
from ddfs.api.event_streams import EventStreams
from ddfs.api.request_body import BodyLimitMiddleware
from ddfs.api.web_security import WebSecurityMiddleware
from ddfs import pages
from ddfs.services import spool
from ddfs.services.upload_parsing import warm_up_parsing
from ddfs.services.password_work import PasswordWork
from ddfs.services.sign_in_limit import SignInLimiter
from ddfs.services.warm_up import read_paths as warm_reads
from ddfs.settings import Settings, get_settings
from ddfs.jobs.inprocess import InProcessEngine, RemoteWake
from ddfs.storage.database import WalCheckpointer, fill_pool, make_engine, make_session_factory

log = logging.getLogger("ddfs")

API_PREFIX = "/api/v1"


@contextmanager
def background_work(settings: Settings, engine: Engine, *, wake_address: str | None = None) -> Iterator[InProcessEngine | None]:
    """What runs once per server, however many HTTP processes it has: the sweep of spool files
    left by a crash, the embedded job engine (its one dispatcher) and the SQLite checkpointer.
    Yields the job engine, or None where none runs here."""
    # Uploads cut off by a crash left their spool files behind; their owners are gone.
    spool.sweep(settings.data_dir / "tmp")
    job_engine = None
    if settings.runs_jobs_in_server:
        job_engine = InProcessEngine(settings.database_url, factory=make_session_factory(engine), workers=settings.job_workers,
                                     heartbeat_s=settings.heartbeat_s, keep_freed_memory=settings.keep_freed_memory,
                                     wake_address=wake_address, busy_timeout_s=settings.sqlite_busy_timeout_s)
        job_engine.start()
    checkpointer = WalCheckpointer(engine).start() if settings.is_sqlite else None
    try:
        yield job_engine
    finally:
        if job_engine is not None:
            job_engine.stop()
        if checkpointer is not None:
            checkpointer.stop()


def warm_up(settings: Settings, engine: Engine, session_factory: sessionmaker[Session]) -> None:
    """What a server process does before it takes requests, so that its first clients do not
    pay for it: the parse fork server's imports (a core for seconds on this 2-core machine),
    and the database pool's connections opened, each having run the routes' reads once
    (:mod:`ddfs.services.warm_up`)."""
    if settings.parse_isolation:
        warm_up_parsing(wait=True)

    def read_paths(connection) -> None:
        with session_factory(bind=connection) as session:
            warm_reads(session=session)

    opened = fill_pool(engine, read_paths)
    log.debug("warmed up: parse fork server, %d database connection(s)", opened)


def create_app(settings: Settings | None = None, *, engine: Engine | None = None, background: bool = True,
               job_wake: RemoteWake | None = None, warm: bool = False) -> FastAPI:
    """The application; ``engine`` is the process's one engine when the caller has built it
    already (``ddfs serve`` migrates through it first), else it is built here.

    With ``background`` off the app is one of several HTTP processes of a server (``ddfs serve
    --workers N``): the server's own process runs :func:`background_work` once, and a job
    queued here wakes its dispatcher through ``job_wake``. Else the app runs that work itself.
    With ``warm`` (``ddfs serve``) the app starts serving only after :func:`warm_up`; else the
    parse fork server starts beside the first requests."""
    settings = settings or get_settings()
    engine = engine if engine is not None else make_engine(settings.database_url, busy_timeout_s=settings.sqlite_busy_timeout_s)
    session_factory = make_session_factory(engine)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        if warm:
            await run_in_threadpool(warm_up, settings, engine, session_factory)
        elif settings.parse_isolation:
            threading.Thread(target=warm_up_parsing, name="parse-fork-server", daemon=True).start()
        try:
            if not background:
                app.state.job_engine = job_wake
                yield
            else:
                with background_work(settings, engine) as job_engine:
                    app.state.job_engine = job_engine
                    yield
        finally:
            engine.dispose()

    app = FastAPI(
        title="DDFS Lab",
        version=__version__,
        description="Measurements, identification and model comparison for dual-driving feed systems "
        "driven by the centre of gravity. All quantities in SI units.",
        lifespan=lifespan,
        # /docs and /redoc are the pages' own (ddfs.pages.api_docs): FastAPI's load from a CDN.
        docs_url=None, redoc_url=None,
    )
    app.state.settings = settings
    app.state.engine = engine
    app.state.session_factory = session_factory
    app.state.sign_in_limiter = SignInLimiter(free_failures=settings.sign_in_free_failures,
                                              max_failures_per_address=settings.sign_in_failures_per_address,
                                              window_s=settings.sign_in_window_min * 60)
    app.state.password_work = PasswordWork()
    app.state.event_streams = EventStreams(max_per_principal=settings.max_streams_per_principal, poll_s=jobs.EVENT_POLL_S)

    # Each router is included in the app itself, not through an /api/v1 router: FastAPI
    # matches an included router's routes once to choose it and again to handle the request,
    # so every level of nesting scanned the routes before the one asked for once more (0.7 ms
    # of a GET's CPU with the nesting, 0.05 ms without; bench/bench_load.py).
    app.include_router(health.router, prefix=API_PREFIX)  # public: liveness for load balancers and compose
    app.include_router(access_routes.router, prefix=API_PREFIX)  # each route declares its own requirement
    # The data: reads need a viewer, changes an engineer with a write credential, deletions
    # an admin (ddfs.api.access.METHOD_POLICY).
    for router in (rigs.router, datasets.router, imports.router, jobs.router, exports.router):
        app.include_router(router, prefix=API_PREFIX, dependencies=[access.by_method])
    pages.install(app, dependencies=[Depends(access.page_principal)])

    problems.install(app)
    access.install(app)
    # Every body is counted as it streams in, against its route's limit (ddfs.api.request_body).
    app.add_middleware(BodyLimitMiddleware, default_limit=settings.max_json_bytes, idle_timeout_s=settings.body_idle_timeout_s)
    # Outermost: a request from a foreign host or origin is refused before anything else runs.
    app.add_middleware(WebSecurityMiddleware, allowed_hosts=settings.allowed_host_names,
                       style_hashes=pages.plotly_inline_style_hashes())
    return app
