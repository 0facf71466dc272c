"""Dependencies the routers share, as ``Annotated`` aliases.

They are ``async``: FastAPI runs a plain ``def`` dependency in its thread pool, and each such
hop (two for a generator: enter and exit) cost more than the database read of a single GET
(about 0.1 ms each idle, far more with 40 busy threads contending for the GIL). What may wait
(taking SQLite's write lock, committing a write) still runs in the thread pool.
"""

from __future__ import annotations

from typing import Annotated, AsyncIterator

from fastapi import Depends, Request
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from ddfs.settings import Settings
from ddfs.services.store import for_writing

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


async def get_app_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_session(request: Request) -> AsyncIterator[Session]:
    """One session per request: committed when the handler returns, rolled back on error.
    Requests that may write declare it up front (SQLite then takes its write lock first).

    A session opens no connection until first used, so creating it here costs nothing; the
    handler (a thread-pool function) uses it after this, never at the same time."""
    session = request.app.state.session_factory()
    write = request.method not in SAFE_METHODS
    try:
        if write:
            await run_in_threadpool(for_writing, session)  # may wait on the busy timeout
        yield session
        if write:
            await run_in_threadpool(session.commit)
        else:
            session.commit()  # ends a read transaction: no lock, no disk write
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


# scope="function": the session commits when the handler returns, before the response is
# sent, so a client never hears "stored" about a transaction that then fails to commit.
SessionDep = Annotated[Session, Depends(get_session, scope="function")]
SettingsDep = Annotated[Settings, Depends(get_app_settings)]
