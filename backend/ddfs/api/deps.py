"""Dependencies the routers share, as ``Annotated`` aliases."""

from __future__ import annotations

from typing import Annotated, Iterator

from fastapi import Depends, Request
from sqlalchemy.orm import Session

from ddfs.settings import Settings
from ddfs.storage.database import for_writing


def get_app_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_session(request: Request) -> Iterator[Session]:
    """One session per request: committed when the handler returns, rolled back on error."""
    session: Session = request.app.state.session_factory()
    try:
        if request.method not in ("GET", "HEAD", "OPTIONS"):
            for_writing(session)
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


SettingsDep = Annotated[Settings, Depends(get_app_settings)]
# scope="function": the session commits when the handler returns, before the response is
# sent, so a client never hears "stored" about a transaction that then fails to commit.
SessionDep = Annotated[Session, Depends(get_session, scope="function")]
