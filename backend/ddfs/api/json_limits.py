"""JSON request bodies nested deeper than ``DDFS_MAX_JSON_DEPTH`` are refused before parsing.

Python's JSON decoder and everything after it (validation, merge-patch, the database's JSON
encoder) recurse once per level: ``meta`` nested a few hundred levels deep ended in a
RecursionError (a 500). The depth is found by a scan that does not recurse
(:func:`ddfs.ingest.limits.json_text_depth`); the body is then handed on unchanged.
"""

from __future__ import annotations

import json

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from ddfs.ingest.limits import json_text_depth

BODY_METHODS = frozenset({"POST", "PUT", "PATCH"})


class JsonDepthMiddleware:
    def __init__(self, app: ASGIApp, *, max_depth: int) -> None:
        self.app = app
        self.max_depth = max_depth

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] not in BODY_METHODS:
            await self.app(scope, receive, send)
            return
        content_type = dict(scope.get("headers", [])).get(b"content-type", b"").split(b";")[0].strip().lower()
        if content_type != b"application/json" and not content_type.endswith(b"+json"):
            await self.app(scope, receive, send)
            return
        chunks, more = [], True
        messages: list[Message] = []
        while more:
            message = await receive()
            messages.append(message)
            if message["type"] != "http.request":
                break
            chunks.append(message.get("body", b""))
            more = message.get("more_body", False)
        depth = json_text_depth(b"".join(chunks))
        if depth > self.max_depth:
            body = json.dumps({"type": "about:blank", "title": "Nested too deep", "status": 422,
                               "detail": f"the JSON body is nested {depth} levels deep; at most {self.max_depth} are accepted "
                                         "(DDFS_MAX_JSON_DEPTH)"}).encode()
            await send({"type": "http.response.start", "status": 422,
                        "headers": [(b"content-type", b"application/problem+json"), (b"content-length", str(len(body)).encode())]})
            await send({"type": "http.response.body", "body": body})
            return
        pending = list(messages)

        async def replay() -> Message:
            return pending.pop(0) if pending else await receive()

        await self.app(scope, replay, send)
