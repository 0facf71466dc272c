"""The connection-level bounds of ``ddfs serve``: how long a client may take to send a
request's headers, how long an idle keep-alive connection stays open, how many connections
one HTTP process serves at once.

uvicorn arms its keep-alive timer only once a response is complete: a connection that never
finishes its first request's headers was held for as long as the client liked (3,000 such
connections held for 60 s took one file handle each, and nothing closed them).
:class:`HeaderTimeoutProtocol` (uvicorn's httptools protocol, the one ``http="auto"`` picks
here) closes a connection whose request headers are not complete ``header_timeout_s`` after
its first byte, or after the connection opened. A body that stalls is bounded by the
application (:class:`ddfs.api.request_body.BodyLimitMiddleware`, ``body_idle_timeout_s``
between two parts of it), since only the route knows whether a body is still expected.
"""

from __future__ import annotations

import asyncio
from typing import Any

import uvicorn
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from ddfs.settings import Settings


#: Where :func:`uvicorn_config` leaves the header timeout on ``uvicorn.Config`` (the config reaches
#: each HTTP worker process pickled, its attributes with it).
CONFIG_ATTRIBUTE = "ddfs_header_timeout_s"


class HeaderTimeoutProtocol(HttpToolsProtocol):
    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        self._header_timer: asyncio.TimerHandle | None = None
        self._awaiting_headers = True
        super().connection_made(transport)
        self._arm()

    def _arm(self) -> None:
        if self._header_timer is None:
            self._header_timer = self.loop.call_later(getattr(self.config, CONFIG_ATTRIBUTE), self._headers_too_slow)

    def _disarm(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _headers_too_slow(self) -> None:
        self._header_timer = None
        if self._awaiting_headers and not self.transport.is_closing():
            self.transport.close()

    def on_message_begin(self) -> None:  # the first byte of a request (after a keep-alive wait too)
        super().on_message_begin()
        self._awaiting_headers = True
        self._arm()

    def on_headers_complete(self) -> None:
        self._awaiting_headers = False
        self._disarm()
        super().on_headers_complete()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        super().connection_lost(exc)


def uvicorn_config(app: Any, settings: Settings, **options: Any) -> uvicorn.Config:
    """``uvicorn.Config(app, **options)`` (both ways of serving) with the bounds on connections
    of ``settings`` and its log level."""
    config = uvicorn.Config(app, log_level=settings.log_level, http=HeaderTimeoutProtocol, timeout_keep_alive=settings.keep_alive_s,
                            # uvicorn answers 503 to a request that arrives while the process has this many
                            # connections or tasks; the connections themselves stay bounded by the timeouts.
                            limit_concurrency=settings.max_connections, **options)
    setattr(config, CONFIG_ATTRIBUTE, settings.header_timeout_s)
    return config
