"""``Idempotency-Key``: a repeated key returns the first response instead of doing the work again.

The record is written in the same transaction as the work, so either both exist or neither.
Two concurrent requests with one key: the second one's insert hits the primary key, its
transaction rolls back, and it answers with the stored response.
"""

from __future__ import annotations

from typing import Any, Callable

from fastapi.responses import JSONResponse
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from ddfs.storage.models import IdempotencyRecord


def replay_or_run(*, session: Session, scope: str, key: str | None, status_code: int, run: Callable[[], dict[str, Any]]):
    if not key:
        return JSONResponse(run(), status_code=status_code)
    previous = session.get(IdempotencyRecord, (key, scope))
    if previous is not None:
        return JSONResponse(previous.body, status_code=previous.status_code, headers={"Idempotent-Replayed": "true"})
    body = run()
    try:
        with session.begin_nested():
            session.add(IdempotencyRecord(key=key, scope=scope, status_code=status_code, body=body))
    except IntegrityError:
        session.rollback()
        previous = session.get(IdempotencyRecord, (key, scope))
        if previous is not None:
            return JSONResponse(previous.body, status_code=previous.status_code, headers={"Idempotent-Replayed": "true"})
        raise
    return JSONResponse(body, status_code=status_code)
