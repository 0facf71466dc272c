"""``Idempotency-Key``: a repeated key returns the first request's outcome instead of doing the
work again.

The record is written in the same transaction as the work, so either both exist or neither.
Two concurrent requests with one key: the second one's insert hits the primary key, its
transaction rolls back, and it answers with the stored response.

Following the IETF Idempotency-Key draft (draft-ietf-httpapi-idempotency-key-header), a key
reused with a *different* request is refused with 422 naming what differs (``differences``);
a replay may answer with the resource's current state (``current``) rather than the stored
first body, so that a retry of a job submission shows the job as it is now, not "queued".
"""

from __future__ import annotations

from typing import Any, Callable

from fastapi.responses import JSONResponse
from sqlalchemy.orm import Session

from ddfs.services.errors import Invalid
from ddfs.services.store import remember_response, replayed_response

REPLAYED = {"Idempotent-Replayed": "true"}


def _replay(previous: tuple[int, Any], key: str, differences: Callable[[dict], list[str]] | None,
            current: Callable[[dict], dict | None] | None) -> JSONResponse:
    status_code, first_body = previous
    differ = differences(first_body) if differences else []
    if differ:
        raise Invalid(f"Idempotency-Key {key!r} was first used with another request: {', '.join(differ)} differ. "
                      "Use a new key for a new request.",
                      errors=[{"field": name, "message": "differs from the first request with this Idempotency-Key"} for name in differ])
    body = (current(first_body) if current else None) or first_body
    return JSONResponse(body, status_code=status_code, headers=REPLAYED)


def replay_or_run(*, session: Session, scope: str, key: str | None, status_code: int, run: Callable[[], dict[str, Any]],
                  differences: Callable[[dict], list[str]] | None = None,
                  current: Callable[[dict], dict | None] | None = None) -> JSONResponse:
    """Run ``run`` once per ``(key, scope)``; replay its outcome for repeats.

    Parameters
    ----------
    differences : callable, optional
        Given the first response body, the names of the request fields in which this request
        differs from the first one (empty when it is the same request). Any -> 422.
    current : callable, optional
        Given the first response body, the resource's current representation for the replay
        (None: replay the stored body).
    """
    if not key:
        return JSONResponse(run(), status_code=status_code)
    previous = replayed_response(session, key=key, scope=scope)
    if previous is not None:
        return _replay(previous, key, differences, current)
    body = run()
    if not remember_response(session, key=key, scope=scope, status_code=status_code, body=body):
        # a concurrent request with this key stored its response first
        previous = replayed_response(session, key=key, scope=scope)
        if previous is None:
            raise RuntimeError(f"Idempotency-Key {key!r} collided but no stored response was found")
        return _replay(previous, key, differences, current)
    return JSONResponse(body, status_code=status_code)
