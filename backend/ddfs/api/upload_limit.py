"""Refuse request bodies over DDFS_MAX_UPLOAD_MB while they stream in, not after.

The check sits in front of the multipart parser: a declared Content-Length over the limit is
refused before a byte is read, and a chunked body is cut off as soon as it passes the limit,
so a 10 GB upload never reaches the disk or memory.
"""

from __future__ import annotations

import json

from fastapi import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

# Multipart framing (boundaries, part headers, form fields) adds a little to the file itself.
FRAMING_ALLOWANCE = 64 * 1024


class _TooLarge(HTTPException):
    """Raised from ``receive``; FastAPI re-raises HTTPExceptions from body parsing as they are,
    so the problem handler answers 413 (other exceptions there would become a 400)."""


class UploadLimitMiddleware:
    def __init__(self, app: ASGIApp, *, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.limit = max_bytes + FRAMING_ALLOWANCE

    async def _refuse(self, send: Send) -> None:
        body = json.dumps(
            {
                "type": "about:blank",
                "title": "Upload too large",
                "status": 413,
                "detail": f"the request body is larger than the limit of {self.max_bytes / 2**20:g} MiB (DDFS_MAX_UPLOAD_MB)",
            }
        ).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/problem+json"), (b"content-length", str(len(body)).encode()), (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] not in ("POST", "PUT", "PATCH"):
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", []):
            if name == b"content-length" and value.isdigit() and int(value) > self.limit:
                await self._refuse(send)
                return
        received = 0
        started = False

        async def limited_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.limit:
                    raise _TooLarge(413, f"the request body is larger than the limit of {self.max_bytes / 2**20:g} MiB (DDFS_MAX_UPLOAD_MB)")
            return message

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except _TooLarge:
            if not started:
                await self._refuse(send)
