"""Errors as ``application/problem+json`` (RFC 9457): ``title``, ``status``, ``detail``.

Bad input must never surface as a 500; every exception the services raise on purpose maps
here to a 4xx, and a database that cannot be reached maps to 503 with ``Retry-After``.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DBAPIError, OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.requests import ClientDisconnect

from ddfs.ingest import IngestError
from ddfs.pages.routes import not_found_page
from ddfs.science.rig import RigValidationError
from ddfs.services.errors import ServiceError

log = logging.getLogger("ddfs.api")

PROBLEM = "application/problem+json"
RETRY_AFTER_S = 5


def problem(status: int, title: str, detail: str, *, errors: list[dict[str, Any]] | None = None, headers: dict[str, str] | None = None) -> JSONResponse:
    body: dict[str, Any] = {"type": "about:blank", "title": title, "status": status, "detail": detail}
    if errors:
        body["errors"] = errors
    return JSONResponse(body, status_code=status, media_type=PROBLEM, headers=headers)


# What an unreachable or busy database says, on psycopg and on sqlite3.
UNAVAILABLE = ("connection", "could not connect", "server closed", "terminating", "database is locked",
               "unable to open database", "the database system is", "timeout")


def _is_unavailable(exc: DBAPIError) -> bool:
    text = str(exc.orig).lower()
    return exc.connection_invalidated or any(marker in text for marker in UNAVAILABLE)


def _field(loc: tuple[Any, ...]) -> str:
    parts = [str(p) for p in loc if p not in ("body", "query", "path", "header", "form")]
    return ".".join(parts) or "request"


def _wants_page(request: Request) -> bool:
    """A browser navigating to a page (not a script, not the API) is shown an HTML page."""
    return not request.url.path.startswith("/api/") and "text/html" in request.headers.get("accept", "")


def install(app: FastAPI) -> None:
    @app.exception_handler(ServiceError)
    async def _service(_: Request, exc: ServiceError):
        return problem(exc.status, exc.title, exc.detail, errors=exc.errors, headers=exc.headers)

    @app.exception_handler(IngestError)
    async def _ingest(_: Request, exc: IngestError):
        return problem(exc.status, exc.title, exc.detail)

    @app.exception_handler(RigValidationError)
    async def _rig(_: Request, exc: RigValidationError):
        detail = "; ".join(f"{e['field']}: {e['message']}" for e in exc.errors) or str(exc)
        return problem(422, "Invalid rig parameters", detail, errors=exc.errors)

    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError):
        errors = [{"field": _field(tuple(e.get("loc", ()))), "message": e.get("msg", "invalid")} for e in exc.errors()]
        detail = "; ".join(f"{e['field']}: {e['message']}" for e in errors)
        return problem(422, "Invalid request", detail, errors=errors)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException):
        if exc.status_code == 404 and _wants_page(request):
            return not_found_page(request, f"There is no page at {request.url.path}")
        title = {404: "Not found", 405: "Method not allowed", 408: "Request body too slow", 413: "Request body too large"}.get(exc.status_code, "Error")
        return problem(exc.status_code, title, str(exc.detail), headers=getattr(exc, "headers", None))

    @app.exception_handler(OperationalError)
    async def _db_down(_: Request, exc: OperationalError):
        if not _is_unavailable(exc):  # a schema or SQL error is ours to fix, not an outage
            log.exception("database error")
            return problem(500, "Internal error", "a database error occurred; it has been logged")
        log.warning("database unavailable: %s", exc.orig)
        return problem(503, "Database unavailable", "the database cannot be reached or is busy; retry shortly",
                       headers={"Retry-After": str(RETRY_AFTER_S)})

    @app.exception_handler(DBAPIError)
    async def _db_error(_: Request, exc: DBAPIError):
        if exc.connection_invalidated:
            return problem(503, "Database unavailable", "the database connection was lost; retry shortly", headers={"Retry-After": str(RETRY_AFTER_S)})
        log.exception("database error")
        return problem(500, "Internal error", "a database error occurred; it has been logged")

    @app.exception_handler(ClientDisconnect)
    async def _gone(request: Request, _: ClientDisconnect):
        # The client closed the connection before its body was in (an upload cancelled, a
        # network cut): nothing was stored and nobody reads the answer; not a server error.
        log.info("client went away during %s %s", request.method, request.url.path)
        return problem(499, "Client closed the request", "the connection closed before the request body was received")

    @app.exception_handler(Exception)
    async def _unexpected(_: Request, exc: Exception):
        log.exception("unhandled error")
        return problem(500, "Internal error", f"an unexpected error occurred ({type(exc).__name__}); it has been logged")
