"""Stored first responses of requests sent with an ``Idempotency-Key``."""

from __future__ import annotations

from typing import Any

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from ddfs.storage.models import IdempotencyRecord


def get(session: Session, *, key: str, scope: str) -> tuple[int, Any] | None:
    """(status code, body) stored for ``key`` in ``scope``, or None."""
    row = session.get(IdempotencyRecord, (key, scope))
    return None if row is None else (row.status_code, row.body)


def add(session: Session, *, key: str, scope: str, status_code: int, body: Any) -> bool:
    """Store the response in the session's transaction; False when a concurrent request
    stored one for the same key first (this transaction is then rolled back)."""
    try:
        with session.begin_nested():
            session.add(IdempotencyRecord(key=key, scope=scope, status_code=status_code, body=body))
    except IntegrityError:
        session.rollback()
        return False
    return True
