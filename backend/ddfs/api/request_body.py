"""Request bodies bounded by route while they stream in, and the sender known before a byte
of a body is read.

Every route takes one kind of body (:func:`body_limit` on its endpoint; ``"json"`` when it
says nothing):

* ``"sign_in"``: the public sign-in, :data:`SIGN_IN_BODY_BYTES`;
* ``"json"``: every other JSON write, ``DDFS_MAX_JSON_KB`` (64 KiB);
* ``"upload"``: a file streamed to disk as it arrives, ``DDFS_MAX_UPLOAD_MB``.

:class:`BoundedRoute` (the route class of every router) sets its limit on the request before
the handler runs, refuses a declared ``Content-Length`` over it at once, and on a route that
needs a principal authenticates the sender first; only then is a JSON body read, and its
nesting checked (``DDFS_MAX_JSON_DEPTH``) whatever ``Content-Type`` headers it came with:
FastAPI parses a body as JSON by the first of them. :class:`BodyLimitMiddleware` counts the
bytes each ``receive`` hands on and stops the body as soon as it passes the limit, so
neither a JSON body nor an upload is ever buffered beyond its route's limit.

Before, one middleware buffered every JSON body whole before anything else ran and the only
bound was the 512 MiB upload limit: a 250 MiB body to the public sign-in took 41 s and 4.7 GB.
"""

from __future__ import annotations

import asyncio
import json
from typing import Any, Callable, Coroutine, TypeVar

from fastapi import HTTPException, Request, Response
from fastapi.routing import APIRoute
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from ddfs.api.access import authenticate
from ddfs.ingest.limits import check_json_depth
from ddfs.settings import Settings

#: The sign-in's body: a name of at most 100 and a password of at most 1000 characters, each
#: at most 12 bytes as JSON (a character outside the BMP escaped as two \\u sequences).
SIGN_IN_BODY_BYTES = 16 * 1024
#: Multipart framing (boundaries, part headers, form fields) beside the uploaded file itself.
UPLOAD_FRAMING_BYTES = 64 * 1024
#: Where :class:`BoundedRoute` leaves ``(limit, kind)`` for :class:`BodyLimitMiddleware` to read.
LIMIT_KEY = "ddfs.body_limit"
SETTING = {"sign_in": "the sign-in's own limit", "json": "DDFS_MAX_JSON_KB", "upload": "DDFS_MAX_UPLOAD_MB"}

F = TypeVar("F", bound=Callable[..., Any])


def body_limit(kind: str) -> Callable[[F], F]:
    """Declare the body an endpoint takes: ``"sign_in"``, ``"json"`` (the default) or ``"upload"``."""
    if kind not in SETTING:
        raise ValueError(f"body kind must be one of {', '.join(SETTING)}, got {kind!r}")

    def mark(endpoint: F) -> F:
        endpoint.body_kind = kind  # type: ignore[attr-defined]
        return endpoint

    return mark


def body_kind(endpoint: Callable[..., Any]) -> str:
    return getattr(endpoint, "body_kind", "json")


def limit_of(kind: str, settings: Settings) -> int:
    """Bytes a request body of ``kind`` may have."""
    if kind == "upload":
        return settings.max_upload_bytes + UPLOAD_FRAMING_BYTES
    return SIGN_IN_BODY_BYTES if kind == "sign_in" else settings.max_json_bytes


class BodyRefused(HTTPException):
    """Raised from ``receive`` or before it; FastAPI re-raises HTTPExceptions from reading a
    body as they are, so the problem handler answers. The connection is closed after the
    answer: the rest of the body is never read."""

    title = "Request body refused"

    def __init__(self, status: int, detail: str):
        super().__init__(status, detail, headers={"Connection": "close"})


class BodyTooLarge(BodyRefused):
    title = "Request body too large"

    def __init__(self, limit: int, kind: str):
        size = f"{limit / 2**20:g} MiB" if limit >= 2**20 else f"{limit / 1024:g} KiB"
        super().__init__(413, f"the request body is larger than the limit of {size} for this route ({SETTING[kind]})")


class BodyTooSlow(BodyRefused):
    title = "Request body too slow"

    def __init__(self, idle_s: float):
        super().__init__(408, f"no part of the request body arrived for {idle_s:g} s (DDFS_BODY_IDLE_TIMEOUT_S)")


def _declared_length(scope: Scope) -> int | None:
    for name, value in scope.get("headers", ()):
        if name == b"content-length":
            return int(value) if value.isdigit() else None
    return None


class BodyLimitMiddleware:
    """Counts the body bytes each ``receive`` hands on against the limit the route set in the
    scope (:data:`LIMIT_KEY`; the JSON limit until a route has set one) and raises
    :class:`BodyTooLarge` past it; and :class:`BodyTooSlow` when, the body not yet complete,
    no part of it arrives for ``idle_timeout_s`` (a later ``receive``, waiting for the client
    to go away, waits as long as it needs)."""

    def __init__(self, app: ASGIApp, *, default_limit: int, idle_timeout_s: float) -> None:
        self.app = app
        self.default_limit = default_limit
        self.idle_timeout_s = idle_timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        received = 0
        complete = False
        started = False

        async def limited_receive() -> Message:
            nonlocal received, complete
            limit, kind = scope.get(LIMIT_KEY, (self.default_limit, "json"))
            if complete:
                return await receive()
            try:
                message = await asyncio.wait_for(receive(), self.idle_timeout_s)
            except asyncio.TimeoutError:
                raise BodyTooSlow(self.idle_timeout_s) from None
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise BodyTooLarge(limit, kind)
                complete = not message.get("more_body", False)
            else:
                complete = True
            return message

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except BodyRefused as exc:  # raised where no handler turned it into an answer
            if started:
                raise
            body = json.dumps({"type": "about:blank", "title": exc.title, "status": exc.status_code, "detail": exc.detail}).encode()
            await send({"type": "http.response.start", "status": exc.status_code,
                        "headers": [(b"content-type", b"application/problem+json"), (b"content-length", str(len(body)).encode()),
                                    (b"connection", b"close")]})
            await send({"type": "http.response.body", "body": body})


class BoundedRoute(APIRoute):
    """A route whose body is bounded by its kind (:func:`body_limit`), read only once the
    sender is authenticated, and checked for nesting before FastAPI parses it."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()
        kind = body_kind(self.endpoint)
        reads_body = self.body_field is not None  # FastAPI reads and parses it before the dependencies
        public = kind == "sign_in"

        async def bounded(request: Request) -> Response:
            limit = limit_of(kind, request.app.state.settings)
            request.scope[LIMIT_KEY] = (limit, kind)
            declared = _declared_length(request.scope)
            if declared is not None and declared > limit:
                raise BodyTooLarge(limit, kind)
            if reads_body:
                if not public:
                    await authenticate(request)  # 401/403 before a byte of the body is read
                raw = await request.body()  # bounded by BodyLimitMiddleware; FastAPI then reads this copy
                check_json_depth(raw, limit=request.app.state.settings.max_json_depth, what="the JSON body")
            return await handler(request)

        return bounded
