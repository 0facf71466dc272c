"""The FastAPI application: REST API under /api/v1 and the pages.

``create_app`` builds everything from a :class:`~ddfs.settings.Settings`; it runs no migrations
(``ddfs serve`` does that as a start-up step) so importing or testing the app never changes a
database behind one's back.
"""

from __future__ import annotations

import logging
from contextlib import asynccontextmanager

from fastapi import APIRouter, FastAPI
from sqlalchemy.engine import Engine

from ddfs import __version__
from ddfs.api import problems
from ddfs.api.routes import datasets, health, jobs, rigs
from ddfs.api.upload_limit import UploadLimitMiddleware
from ddfs import pages
from ddfs.settings import Settings, get_settings
from ddfs.jobs.inprocess import InProcessEngine
from ddfs.storage.database import WalCheckpointer, make_engine, make_session_factory

log = logging.getLogger("ddfs")


def create_app(settings: Settings | None = None, *, engine: Engine | None = None) -> FastAPI:
    """The application; ``engine`` is the process's one engine when the caller has built it
    already (``ddfs serve`` migrates through it first), else it is built here."""
    settings = settings or get_settings()
    engine = engine if engine is not None else make_engine(settings.database_url)
    session_factory = make_session_factory(engine)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        # The embedded job engine runs inside the server only where no distributed workers
        # take the jobs (SQLite, or DDFS_JOB_BACKEND=inprocess), and only if asked for workers.
        job_engine = None
        if settings.effective_job_backend == "inprocess" and settings.job_workers > 0:
            job_engine = InProcessEngine(settings.database_url, factory=session_factory, workers=settings.job_workers, heartbeat_s=settings.heartbeat_s,
                                         keep_freed_memory=settings.keep_freed_memory)
            job_engine.start()
        app.state.job_engine = job_engine
        checkpointer = WalCheckpointer(engine).start() if settings.is_sqlite else None
        try:
            yield
        finally:
            if job_engine is not None:
                job_engine.stop()
            if checkpointer is not None:
                checkpointer.stop()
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

    api = APIRouter(prefix="/api/v1")
    api.include_router(health.router)
    api.include_router(rigs.router)
    api.include_router(datasets.router)
    api.include_router(jobs.router)
    app.include_router(api)
    pages.install(app)

    problems.install(app)
    app.add_middleware(UploadLimitMiddleware, max_bytes=settings.max_upload_bytes)
    return app
