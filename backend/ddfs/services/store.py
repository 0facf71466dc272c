"""The store as the API and the pages reach it: a transaction per request, the database's
health, and the largest row id. Routers and pages import this, never ``ddfs.storage``
(import-linter contract "The API and the pages reach the store through the services")."""

from __future__ import annotations

from typing import Any

from sqlalchemy.engine import Engine

from ddfs.storage import idempotency as idempotency_repo
from ddfs.storage.database import for_writing, ping, session_scope
from ddfs.storage.migrate import current_revision
from ddfs.storage.models import MAX_DB_ID

__all__ = ["MAX_DB_ID", "for_writing", "session_scope", "database_health", "replayed_response", "remember_response"]


def database_health(engine: Engine) -> dict[str, Any]:
    """``{"ok", "database", "migration", "detail"}``: whether the database answers, and at which migration."""
    try:
        ping(engine)
        return {"ok": True, "database": engine.dialect.name, "migration": current_revision(engine), "detail": None}
    except Exception as exc:  # any failure to reach the database is "unavailable"
        return {"ok": False, "database": engine.dialect.name, "migration": None, "detail": str(exc).splitlines()[0] if str(exc) else type(exc).__name__}


def replayed_response(session, *, key: str, scope: str) -> tuple[int, Any] | None:
    return idempotency_repo.get(session, key=key, scope=scope)


def remember_response(session, *, key: str, scope: str, status_code: int, body: Any) -> bool:
    return idempotency_repo.add(session, key=key, scope=scope, status_code=status_code, body=body)
