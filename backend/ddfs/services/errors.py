"""Errors the services raise; the API maps each to an HTTP problem response."""

from __future__ import annotations

from typing import Any, TypeVar

T = TypeVar("T")


class ServiceError(Exception):
    """A request that cannot be carried out, with the HTTP status that says why."""

    status = 400
    title = "Bad request"

    def __init__(self, detail: str, *, errors: list[dict[str, Any]] | None = None, headers: dict[str, str] | None = None):
        super().__init__(detail)
        self.detail = detail
        self.errors = errors or []
        self.headers = headers or {}


class NotFound(ServiceError):
    status = 404
    title = "Not found"


def found(record: T | None, what: str, record_id: object) -> T:
    """``record`` as read by its id; a 404 naming the ``what`` (a dataset, a job) and the id when
    there is none. Every service's get by id ends in this one check."""
    if record is None:
        raise NotFound(f"no {what} with id {record_id}")
    return record


class Conflict(ServiceError):
    status = 409
    title = "Conflict"


class Invalid(ServiceError):
    status = 422
    title = "Invalid input"


class TooLarge(ServiceError):
    status = 413
    title = "Upload too large"


class Unauthorized(ServiceError):
    """No valid credentials: RFC 6750 asks for the challenge naming the scheme."""

    status = 401
    title = "Not signed in"

    def __init__(self, detail: str, *, error: str | None = None):
        challenge = 'Bearer realm="ddfs"' + (f', error="{error}"' if error else "")
        super().__init__(detail, headers={"WWW-Authenticate": challenge})


class Forbidden(ServiceError):
    status = 403
    title = "Forbidden"
