"""Dependencies the routers share, as ``Annotated`` aliases."""

from __future__ import annotations

from typing import Annotated, Iterator

from fastapi import Depends, Request
from sqlalchemy.orm import Session

from ddfs.settings import Settings
from ddfs.services.store import session_scope


def get_app_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_session(request: Request) -> Iterator[Session]:
    """One session per request: committed when the handler returns, rolled back on error.
    Requests that may write declare it up front (SQLite then takes its write lock first)."""
    write = request.method not in ("GET", "HEAD", "OPTIONS")
    with session_scope(request.app.state.session_factory, write=write) as session:
        yield session


# scope="function": the session commits when the handler returns, before the response is
# sent, so a client never hears "stored" about a transaction that then fails to commit.
SessionDep = Annotated[Session, Depends(get_session, scope="function")]
SettingsDep = Annotated[Settings, Depends(get_app_settings)]
