"""Parse a file in a child process with a memory and a time limit.

The importers rest on C libraries (pandas' tokenizer, scipy's MAT reader, HDF5, npTDMS); a
crafted file can make one allocate without bound, spin, or crash outright (the importer
fuzz test found a MAT v5 file on which ``scipy.io.loadmat`` segfaults). Run in the server's
process, any of these takes the server down. Here the parse runs in a process forked from a
small preloaded server process (``forkserver``: no threads or database connections are
inherited), with ``RLIMIT_AS`` bounding its memory and a wall-clock deadline its time. The
parent receives the parsed dataset, or turns the child's end into an :class:`IngestError`.
"""

from __future__ import annotations

import multiprocessing
import os
import pathlib
import resource
import signal
import time
from dataclasses import dataclass
from typing import Any, Mapping

from .dataset import ParsedDataset
from .errors import IngestError
from .limits import DEFAULT_LIMITS, IngestLimits

#: Modules the fork server imports once, so that each child starts with them loaded.
PRELOAD = ["ddfs.ingest", "ddfs.ingest.csv_format", "ddfs.ingest.mat_format", "ddfs.ingest.tdms_format",
           "ddfs.ingest.uff_format", "ddfs.ingest.text_frf", "scipy.io", "h5py", "nptdms", "pyuff"]


@dataclass(frozen=True)
class Isolation:
    """Bounds of one parse: ``memory_bytes`` of address space beyond the child's start, and
    ``timeout_s`` of wall-clock time."""

    memory_bytes: int = 4 << 30
    timeout_s: float = 120.0


_context = None


def _ctx():
    global _context
    if _context is None:
        _context = multiprocessing.get_context("forkserver")
        _context.set_forkserver_preload(PRELOAD)
    return _context


def warm_up() -> None:
    """Start the fork server now (it imports the importers once: seconds on a cold machine),
    so that the first upload does not wait for it."""
    _ctx()
    from multiprocessing import forkserver

    forkserver.ensure_running()


def _vm_bytes() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")


def _child(conn, path: str, filename: str, kind: str, meta: Mapping[str, Any], limits: IngestLimits, memory_bytes: int,
           cpu_s: float) -> None:
    # Address space, not resident memory: what a bomb asks for is refused at the allocation.
    resource.setrlimit(resource.RLIMIT_AS, (_vm_bytes() + memory_bytes,) * 2)
    # CPU time too: a child whose server died (and so stopped watching the clock) still ends.
    resource.setrlimit(resource.RLIMIT_CPU, (int(cpu_s) + 1, int(cpu_s) + 2))
    from ddfs.ingest import parse_file

    try:
        result: Any = parse_file(pathlib.Path(path), filename=filename, kind=kind, meta=meta, limits=limits)
    except IngestError as exc:
        result = ("error", exc.title, exc.detail, exc.status)
    except MemoryError:
        result = ("memory",)
    except Exception as exc:  # noqa: BLE001 - a library's failure on bad bytes is a bad file
        result = ("error", "Unreadable file", f"the {filename!r} importer failed: {type(exc).__name__}: {exc}"[:2000], 422)
    try:
        conn.send(result)
    except MemoryError:
        conn.send(("memory",))
    conn.close()


def parse_file_isolated(
    path: pathlib.Path, *, filename: str, kind: str, meta: Mapping[str, Any] | None = None,
    limits: IngestLimits = DEFAULT_LIMITS, isolation: Isolation = Isolation(),
) -> ParsedDataset:
    """:func:`ddfs.ingest.parse_file` in a child process; same arguments and result, and an
    :class:`IngestError` (413 or 422) when the child runs out of memory or time or dies."""
    ctx = _ctx()
    receive, send = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_child, args=(send, str(path), filename, kind, dict(meta or {}), limits, isolation.memory_bytes, isolation.timeout_s),
                        daemon=True, name="ddfs-parse")
    child.start()
    send.close()
    deadline = time.monotonic() + isolation.timeout_s
    try:
        result = None
        while result is None:
            left = deadline - time.monotonic()
            if left <= 0:
                raise IngestError("Parse took too long", f"parsing {filename!r} took longer than {isolation.timeout_s:g} s "
                                  "(DDFS_PARSE_TIMEOUT_S); the file is too large or malformed", status=422)
            if receive.poll(min(left, 0.5)):
                try:
                    result = receive.recv()
                except EOFError:
                    result = ("died",)
            elif not child.is_alive() and not receive.poll(0):
                result = ("died",)
    finally:
        if child.is_alive():
            child.kill()
        child.join(5)
        receive.close()
    if isinstance(result, ParsedDataset):
        return result
    if result[0] == "error":
        raise IngestError(result[1], result[2], status=result[3])
    if result[0] == "memory" or child.exitcode == -signal.SIGKILL:
        raise IngestError("Parse needs too much memory", f"parsing {filename!r} needs more than "
                          f"{isolation.memory_bytes / 2**20:.0f} MiB (DDFS_PARSE_MEMORY_MB)", status=413)
    code = child.exitcode
    how = f"signal {signal.Signals(-code).name}" if code is not None and code < 0 else f"exit status {code}"
    raise IngestError("Parser crashed", f"the importer for {filename!r} crashed on this file ({how}); the file is malformed", status=422)
