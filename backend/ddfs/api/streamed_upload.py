"""Receive a multipart upload straight into a named file, hashing it on the way.

Starlette's form parser spools an uploaded file to a temporary file with one thread hop per
network chunk (about 0.45 s for 100 MB here, three times a pandas parse of the same file),
and the importers then need a copy under a name. This reader feeds python-multipart's
streaming parser from the request body, buffers the file part in 1 MiB blocks, and writes and
hashes each block on a worker thread, so the file is written once, named, with its sha256
known when the body ends. Small form fields are kept in memory with a size limit.

The event loop does not wait for a block's write: it hands the full blocks to the thread and
goes on receiving and framing the body while they are hashed and written, and waits only
when the thread still holds the previous hand-over (so at most two hand-overs are in memory).
Waiting for each write, as it first did, put the sha256 (about 1 GB/s with SHA-NI) and the
write in series with the receive: 0.25-0.33 s for a 104 MB body, against 0.08-0.11 s for
draining the same body and discarding it.

``on_file(path, filename, fields)`` is called (on the worker thread) once the file's first
block is on disk, with the form fields received so far (those before the file; as the loop
frames ahead of the thread, perhaps some after it): the upload route starts the parse child
there, which then reads the file while the rest of it arrives.
"""

from __future__ import annotations

import asyncio
import hashlib
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, TypeVar

import anyio
from fastapi import HTTPException, Request
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel, ValidationError
from python_multipart.multipart import MultipartParser, parse_options_header

from ddfs.services import spool
from ddfs.services.spool import Spooled

BLOCK_BYTES = 1 << 20
#: Full blocks the event loop frames ahead of the writing thread before it waits for it.
BLOCKS_AHEAD = 8
MAX_FIELD_BYTES = 1 << 20


BaseModelT = TypeVar("BaseModelT", bound=BaseModel)


class UploadFormError(Exception):
    """A multipart body that is not a usable upload form (a 422 naming the problem)."""


@dataclass
class ReceivedUpload:
    fields: dict[str, str] = field(default_factory=dict)
    filename: str | None = None
    file: Spooled | None = None

    def discard(self) -> None:
        if self.file is not None:
            self.file.path.unlink(missing_ok=True)

    def form(self, model: type[BaseModelT]) -> BaseModelT:
        """The form's fields as ``model``, with the file present: else a 422 naming each field."""
        if self.file is None:
            raise RequestValidationError([{"loc": ("file",), "msg": "Field required (a part with a filename)", "type": "missing"}])
        try:
            return model.model_validate(self.fields)
        except ValidationError as exc:
            raise RequestValidationError(exc.errors()) from None


class _Receiver:
    def __init__(self, *, file_field: str, tmp_dir: Path, max_bytes: int, on_file: Callable[[Path, str, dict], None] | None = None):
        self.file_field, self.tmp_dir, self.max_bytes = file_field, tmp_dir, max_bytes
        self._on_file = on_file
        self.result = ReceivedUpload()
        self._header_field = bytearray()
        self._header_value = bytearray()
        self._headers: dict[bytes, bytes] = {}
        self._name: str | None = None
        self._is_file = False
        self._value = bytearray()
        self._pending = bytearray()
        self._out = None
        self._path: Path | None = None
        self._digest = hashlib.sha256()
        self._size = 0
        self._blocks: list[bytearray] = []

    # python-multipart callbacks (synchronous, in the event loop: they only move bytes around)
    def on_part_begin(self) -> None:
        self._headers, self._name, self._is_file = {}, None, False
        self._value = bytearray()

    def on_header_field(self, data: bytes, start: int, end: int) -> None:
        self._header_field += data[start:end]

    def on_header_value(self, data: bytes, start: int, end: int) -> None:
        self._header_value += data[start:end]

    def on_header_end(self) -> None:
        self._headers[bytes(self._header_field).lower()] = bytes(self._header_value)
        self._header_field, self._header_value = bytearray(), bytearray()

    def on_headers_finished(self) -> None:
        disposition, options = parse_options_header(self._headers.get(b"content-disposition", b""))
        if disposition != b"form-data" or b"name" not in options:
            raise UploadFormError("every multipart part needs Content-Disposition: form-data; name=...")
        self._name = options[b"name"].decode("utf-8", "replace")
        if self._name == self.file_field and b"filename" in options:
            if self.result.file is not None or self._path is not None:
                raise UploadFormError(f"send one file per upload (field {self.file_field!r})")
            self._is_file = True
            self.result.filename = options[b"filename"].decode("utf-8", "replace") or "upload"
            self.tmp_dir.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(dir=self.tmp_dir, prefix=spool.prefix())
            self._out, self._path = os.fdopen(fd, "wb"), Path(name)

    def on_part_data(self, data: bytes, start: int, end: int) -> None:
        if self._is_file:
            self._size += end - start
            if self._size > self.max_bytes:
                raise HTTPException(413, f"the file is larger than the limit of {self.max_bytes / 2**20:g} MiB (DDFS_MAX_UPLOAD_MB)")
            # One copy of each byte into the block (a slice of ``data`` would be a second);
            # the block itself is handed on, not copied again.
            self._pending += memoryview(data)[start:end]
            if len(self._pending) >= BLOCK_BYTES:
                self._blocks.append(self._pending)
                self._pending = bytearray()
        else:
            self._value += data[start:end]
            if len(self._value) > MAX_FIELD_BYTES:
                raise UploadFormError(f"form field {self._name!r} is longer than {MAX_FIELD_BYTES} bytes")

    def on_part_end(self) -> None:
        if self._is_file:
            self._blocks.append(self._pending)
            self._pending = bytearray()
        elif self._name is not None:
            self.result.fields[self._name] = self._value.decode("utf-8", "replace")

    def take_blocks(self) -> list[bytearray]:
        """The full blocks framed so far, handed on (event loop side)."""
        blocks, self._blocks = self._blocks, []
        return blocks

    # file I/O, on a worker thread
    def write_blocks(self, blocks: list[bytearray]) -> None:
        if self._out is None:  # no file part (yet, or at all): nothing to write
            return
        for block in blocks:
            self._digest.update(block)
            self._out.write(block)
        self._out.flush()  # a reader of the file (the parse child) sees every byte received
        if self._on_file is not None and blocks:
            on_file, self._on_file = self._on_file, None
            on_file(self._path, self.result.filename, dict(self.result.fields))

    def close(self) -> None:
        if self._out is not None:
            self._out.close()
            self._out = None
            self.result.file = Spooled(self._path, self._digest.hexdigest(), self._size)

    def abort(self) -> None:
        if self._out is not None:
            self._out.close()
            self._out = None
        if self._path is not None:
            self._path.unlink(missing_ok=True)


async def receive_upload(request: Request, *, file_field: str, tmp_dir: Path, max_bytes: int,
                         on_file: Callable[[Path, str, dict], None] | None = None) -> ReceivedUpload:
    content_type, options = parse_options_header(request.headers.get("content-type", ""))
    if content_type != b"multipart/form-data" or b"boundary" not in options:
        raise UploadFormError("the upload must be multipart/form-data with a boundary")
    receiver = _Receiver(file_field=file_field, tmp_dir=tmp_dir, max_bytes=max_bytes, on_file=on_file)
    parser = MultipartParser(options[b"boundary"], {
        "on_part_begin": receiver.on_part_begin, "on_part_data": receiver.on_part_data, "on_part_end": receiver.on_part_end,
        "on_header_field": receiver.on_header_field, "on_header_value": receiver.on_header_value,
        "on_header_end": receiver.on_header_end, "on_headers_finished": receiver.on_headers_finished,
    })
    writing: asyncio.Future | None = None  # the hand-over the worker thread holds, if any
    try:
        async for chunk in request.stream():
            parser.write(chunk)
            if receiver._blocks:
                if writing is not None and (writing.done() or len(receiver._blocks) >= BLOCKS_AHEAD):
                    # shielded: asyncio cancels the task a cancelled task awaits, which would
                    # leave its thread writing (and calling on_file) after the abort below
                    await asyncio.shield(writing)  # raises that write's error, if any
                    writing = None
                if writing is None:
                    # A task of its own, outside the request's cancel scope: once started, a
                    # write always finishes, and the file is closed only after it.
                    writing = asyncio.ensure_future(anyio.to_thread.run_sync(receiver.write_blocks, receiver.take_blocks()))
        parser.finalize()
        if writing is not None:
            await asyncio.shield(writing)
            writing = None
        await anyio.to_thread.run_sync(receiver.write_blocks, receiver.take_blocks())
        receiver.close()
    except BaseException as exc:
        if writing is not None:
            with anyio.CancelScope(shield=True):  # a cancelled request still waits for the thread
                await asyncio.wait([writing])
            if not writing.cancelled():
                writing.exception()  # retrieved: the error that ends the upload is ``exc``
        receiver.abort()  # a cancelled request (the client went away) leaves no spool file
        if type(exc).__module__.startswith("python_multipart"):  # a malformed body
            raise UploadFormError(f"the multipart body is malformed ({exc})") from None
        raise
    return receiver.result
