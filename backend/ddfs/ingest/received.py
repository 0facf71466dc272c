"""A file that is still arriving, as a parse child sees it.

The server writes an upload to its spool file as the body comes in and starts the parse child
at the first block, so that the CSV tokenizer runs while the rest of the file is received
(on two cores the parse then costs the upload little more than its tail). The child reads the
spool file through :meth:`ReceivedFile.stream`, which waits at the current end of the file
instead of reporting end-of-file, until the server says how large the file is: bytes below
the file's size are final (the server only appends).

The form fields may come after the file (curl sends them in command-line order), so the
request (kind, meta and import settings) is known for certain only at the end of the body. The server passes
what it has when the file starts as a *hint*; a reader that depends on the request reads
under the hint and checks it against the final request (:meth:`ReceivedFile.request`).

Messages from the server, on a one-way connection: ``("hint", kind, meta, settings)``,
``("complete", size)`` and ``("request", kind, meta, settings)``. The server's end closing (it died or
gave up) ends the child.
"""

from __future__ import annotations

import io
import pathlib
from typing import Any, Callable

from .errors import IngestError

#: Longest wait between two looks at the file's size while it grows, s (the server does not
#: ring at every block; the wait starts short and doubles while nothing arrives).
MAX_WAIT_S = 0.05
FIRST_WAIT_S = 0.002


class ServerGone(Exception):
    """The server closed its end: nobody will read the result."""


class ReceivedFile:
    """The spool file at ``path`` and the server's messages on ``conn``."""

    def __init__(self, path: pathlib.Path, conn, *, check: Callable[[Any, Any, Any], tuple[Any, dict, Any]]) -> None:
        self.path = pathlib.Path(path)
        self._conn = conn
        # (kind, meta, settings) as sent -> (KindSpec, checked meta, ImportSettings), or an IngestError
        self._check = check
        self.size: int | None = None  # known once the body is complete
        self._hint: tuple[Any, dict, Any] | None = None
        self._request: tuple[Any, dict, Any] | None = None

    # -- messages -----------------------------------------------------------------------
    def _take(self, msg) -> None:
        if msg[0] == "hint":
            self._hint = tuple(msg[1:4])
        elif msg[0] == "complete":
            self.size = msg[1]
        elif msg[0] == "request":
            self._request = tuple(msg[1:4])

    def _wait(self, timeout: float | None) -> None:
        """Take every pending message; wait up to ``timeout`` (None: forever) for the first."""
        try:
            if self._conn.poll(timeout):
                self._take(self._conn.recv())
                while self._conn.poll(0):
                    self._take(self._conn.recv())
        except (EOFError, OSError):
            raise ServerGone() from None

    def hint(self) -> tuple[Any, dict, Any] | None:
        """(kind spec, meta, settings) as far as the server knew them when the file began, checked; None
        when it knew none or they do not pass the checks (the final request will say why)."""
        self._wait(0)
        sent = self._request or self._hint
        if sent is None:
            return None
        try:
            return self._check(*sent)
        except IngestError:
            return None

    def request(self) -> tuple[Any, dict, Any]:
        """The final (kind spec, meta, settings), checked, waiting for the end of the body if need be."""
        while self._request is None:
            self._wait(None)
        return self._check(*self._request)

    def wait_complete(self) -> None:
        """Wait until the whole file is on disk."""
        while self.size is None:
            self._wait(None)

    # -- bytes --------------------------------------------------------------------------
    def head(self, n: int) -> tuple[bytes, bool]:
        """The first ``n`` bytes (fewer when the file is shorter) and whether that is all of it."""
        with self.stream() as fh:
            data = fh.read(n)
            return data, not fh.read(1)

    def stream(self, offset: int = 0) -> io.BufferedReader:
        """A binary reader from ``offset`` that waits for bytes not yet received."""
        raw = _GrowingReader(self)
        raw.seek(offset)
        return io.BufferedReader(raw, buffer_size=1 << 20)


class _GrowingReader(io.RawIOBase):
    def __init__(self, received: ReceivedFile) -> None:
        self._received = received
        self._fh = received.path.open("rb", buffering=0)

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        return self._fh.seek(offset, whence)

    def tell(self) -> int:
        return self._fh.tell()

    def readinto(self, buffer) -> int:
        wait = FIRST_WAIT_S
        while True:
            n = self._fh.readinto(buffer)
            if n:
                return n
            if self._received.size is not None:  # known before this read came up short: the end
                return 0
            self._received._wait(wait)
            wait = min(wait * 2, MAX_WAIT_S)

    def close(self) -> None:
        self._fh.close()
        super().close()
