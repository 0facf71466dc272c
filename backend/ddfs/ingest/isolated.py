"""Parse a file in a child process with a memory and a time limit.

The importers rest on C libraries (pandas' tokenizer, scipy's MAT reader, HDF5, npTDMS); a
crafted file can make one allocate without bound, spin, or crash outright (the importer
fuzz test found a MAT v5 file on which ``scipy.io.loadmat`` segfaults). Run in the server's
process, any of these takes the server down. Here the parse runs in a process forked from a
small preloaded server process (``forkserver``: no threads or database connections are
inherited), with ``RLIMIT_AS`` bounding its memory, ``RLIMIT_CPU`` its processor time, and a
wall-clock deadline (counted from the end of the upload) its time. The parent turns the
child's end into an :class:`IngestError`.

The child is started when an upload's first bytes reach the spool file and reads the file as
it arrives (:mod:`ddfs.ingest.received`), so that the parse overlaps the receiving. It does
not send the parsed arrays back: copying 50 MB of arrays through a pipe cost the parent more
than the parse itself. It applies the caller's ``encode`` to each channel (the store's codec:
shuffle, zstd and sha256, on two threads) and writes the payloads to a file the parent named;
the parent receives an outline (names, units, lengths, meta, warnings) and, per channel, the
encoder's result with its payload replaced by a :class:`FileSpan` of that file.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import pathlib
import resource
import signal
import sys
import threading
import time
import types
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Mapping

import numpy as np

from . import checked_request, parse_received  # the package is whole before any importer reaches here
from .dataset import ParsedDataset
from .errors import IngestError
from .limits import DEFAULT_LIMITS, IngestLimits
from .received import ReceivedFile, ServerGone

#: Modules the fork server imports once, so that each child starts with them loaded.
PRELOAD = ["ddfs.ingest", "ddfs.ingest.csv_format", "ddfs.ingest.mat_format", "ddfs.ingest.tdms_format",
           "ddfs.ingest.uff_format", "ddfs.ingest.text_frf", "ddfs.ingest.text_plan", "ddfs.ingest.lvm_format", "scipy.io", "h5py", "nptdms", "pyuff", "lvm_read"]


@dataclass(frozen=True)
class Isolation:
    """Bounds of one parse: ``memory_bytes`` of address space beyond the child's start, and
    ``timeout_s`` of wall-clock time; and of all parses: at most ``concurrent`` children of one
    server process at once (see :func:`parse_slots`)."""

    memory_bytes: int = 4 << 30
    timeout_s: float = 120.0
    concurrent: int = 1


_slots: dict[int, threading.BoundedSemaphore] = {}
_slots_lock = threading.Lock()


def parse_slots(isolation: Isolation) -> threading.BoundedSemaphore:
    """The process's parse slots: a parse child runs only while it holds one.

    Without them ten uploads at once started ten children, each encoding on two threads, on a
    2-core machine, and each allowed ``memory_bytes``: ten times the memory limit for whoever
    opens ten uploads (40 GiB by default, on a 24 GiB machine). Bounded, the children of a
    process take at most ``concurrent`` cores and ``concurrent`` times the limit."""
    with _slots_lock:
        return _slots.setdefault(isolation.concurrent, threading.BoundedSemaphore(isolation.concurrent))


_context = None


def _main_imports() -> list[str]:
    """The modules that running this process's main module again imports.

    multiprocessing starts every child by running the parent's main module again (as
    ``__mp_main__``): ``ddfs.cli`` under ``python -m ddfs.cli``, the console script (which
    imports ``ddfs.cli``) under ``ddfs serve``, in the server and in each of its HTTP workers.
    Not preloaded in the fork server, those imports cost every parse child 0.3-0.5 CPU s
    before it read a byte (a third of a 104 MB upload's parse). Preloaded, the child finds
    them imported and only runs the main module's own lines. They are the modules of what the
    main module holds at its top level; the main module itself is not preloaded (``runpy``
    warns when a module it runs is imported already)."""
    main = sys.modules.get("__main__")
    own = getattr(getattr(main, "__spec__", None), "name", None)
    held = (v.__name__ if isinstance(v, types.ModuleType) else getattr(v, "__module__", None)
            for v in (vars(main) if main is not None else {}).values())
    # Only names of modules this process has imported: the fork server imports each again.
    return sorted({n for n in held if isinstance(n, str) and n in sys.modules and not n.startswith("_") and n not in ("builtins", own)})


def _ctx(preload: tuple[str, ...] = ()):
    global _context
    if _context is None:
        _context = multiprocessing.get_context("forkserver")
        _context.set_forkserver_preload(PRELOAD + list(preload) + _main_imports())
    return _context


def _nothing() -> None:
    pass


def warm_up(encode: Callable | None = None, *, wait: bool = False) -> None:
    """Start the fork server now (it imports the importers once, and the module of the
    ``encode`` the parses will use: seconds on a cold machine), so that the first upload does
    not wait for it, nor each child for its encoder's import. With ``wait``, return only once
    those imports are done (a server about to take requests: else they take a core's worth of
    its first seconds)."""
    context = _ctx((encode.__module__,) if encode is not None else ())
    from multiprocessing import forkserver

    forkserver.ensure_running()
    if wait:  # the fork server forks its first child only after its imports
        child = context.Process(target=_nothing, name="ddfs-parse-warm-up")
        child.start()
        child.join()


def _vm_bytes() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")


@dataclass(frozen=True)
class FileSpan:
    """``size`` bytes at ``offset`` of the file at ``path``: a payload the child wrote."""

    path: str
    offset: int
    size: int

    def chunks(self, chunk_bytes: int) -> Iterator[bytes]:
        with open(self.path, "rb") as fh:
            fh.seek(self.offset)
            left = self.size
            while left > 0:
                chunk = fh.read(min(chunk_bytes, left))
                if not chunk:
                    raise OSError(f"{self.path} ends {left} bytes short of a payload")
                left -= len(chunk)
                yield chunk


@dataclass(frozen=True)
class ChannelOutline:
    name: str
    unit: str
    length: int


@dataclass(frozen=True)
class MeasurementOutline:
    """A :class:`~ddfs.science.measurement.Measurement` without its values."""

    channels: tuple[ChannelOutline, ...]
    sample_rate: float | None


@dataclass(frozen=True)
class ParsedOutline:
    """A :class:`~ddfs.ingest.dataset.ParsedDataset` without its arrays (what the store needs
    beside the encoded channels)."""

    format: str
    measurement: MeasurementOutline
    meta: dict[str, Any]
    warnings: list[str]

    @classmethod
    def of(cls, parsed: ParsedDataset) -> "ParsedOutline":
        m = parsed.measurement
        return cls(parsed.format, MeasurementOutline(tuple(ChannelOutline(c.name, c.unit, c.length) for c in m.channels), m.sample_rate),
                   parsed.meta, parsed.warnings)


@dataclass(frozen=True)
class RawPayload:
    """The default encoding: the channel's float64 bytes."""

    payload: bytes


def raw_float64(values: np.ndarray) -> RawPayload:
    return RawPayload(np.ascontiguousarray(values, dtype="<f8").tobytes())


#: Above this many samples in all, the child encodes two channels at a time (the codec
#: releases the GIL); below it, threads cost more address space than they save.
THREADED_SAMPLES = 1_000_000


def _encode_into(measurement, encode: Callable, arrays_path: str) -> list:
    channels = measurement.channels
    threads = 2 if sum(c.length for c in channels) > THREADED_SAMPLES else 1
    out = []
    with open(arrays_path, "wb") as fh, ThreadPoolExecutor(max_workers=threads, thread_name_prefix="encode") as pool:
        for encoded in pool.map(encode, (c.values for c in channels)):
            offset = fh.tell()
            fh.write(encoded.payload)
            out.append(dataclasses.replace(encoded, payload=FileSpan(arrays_path, offset, len(encoded.payload))))
    return out


def _child(control, conn, path: str, filename: str, limits: IngestLimits, memory_bytes: int, cpu_s: float,
           encode: Callable, arrays_path: str) -> None:
    # Address space, not resident memory: what a bomb asks for is refused at the allocation.
    resource.setrlimit(resource.RLIMIT_AS, (_vm_bytes() + memory_bytes,) * 2)
    # CPU time too: a child whose server died (and so stopped watching the clock) still ends.
    resource.setrlimit(resource.RLIMIT_CPU, (int(cpu_s) + 1, int(cpu_s) + 2))
    received = ReceivedFile(pathlib.Path(path), control, check=checked_request)
    try:
        parsed = parse_received(received, filename=filename, limits=limits)
        result: Any = ("ok", ParsedOutline.of(parsed), _encode_into(parsed.measurement, encode, arrays_path))
    except ServerGone:
        return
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
    except (BrokenPipeError, OSError):
        return
    conn.close()


@dataclass(frozen=True)
class IsolatedParse:
    """What a parse child hands back: the outline, and per channel the encoder's result whose
    payload is a :class:`FileSpan` of the arrays file."""

    outline: ParsedOutline
    encoded: list


class ParseChild:
    """A parse of the file at ``path`` in a child process, started now, while the file may
    still be arriving. Tell it the request as far as known (:meth:`hint`), then the final size
    and request (:meth:`complete`), and take the :meth:`result`; :meth:`close` always (it ends
    the child if it still runs). ``encode`` must be picklable (a module-level function) and
    return a dataclass with a ``payload`` bytes field."""

    def __init__(self, path: pathlib.Path, *, filename: str, arrays_path: pathlib.Path, limits: IngestLimits = DEFAULT_LIMITS,
                 isolation: Isolation = Isolation(), encode: Callable = raw_float64):
        ctx = _ctx()
        self.filename, self.isolation = filename, isolation
        control_r, self._control = ctx.Pipe(duplex=False)
        self._results, results_w = ctx.Pipe(duplex=False)
        self._child = ctx.Process(
            target=_child, daemon=True, name="ddfs-parse",
            args=(control_r, results_w, str(path), filename, limits, isolation.memory_bytes, isolation.timeout_s, encode, str(arrays_path)))
        self._child.start()
        control_r.close()
        results_w.close()
        self._deadline: float | None = None

    def _send(self, msg) -> None:
        try:
            self._control.send(msg)
        except (BrokenPipeError, OSError):
            pass  # the child has ended: result() says how

    def hint(self, kind: Any, meta: Mapping[str, Any] | None, settings: Any = None) -> None:
        self._send(("hint", kind, dict(meta or {}), settings))

    def complete(self, size: int, kind: Any, meta: Mapping[str, Any] | None, settings: Any = None) -> None:
        """The whole file is on disk (``size`` bytes) and this is the request; the time limit starts."""
        self._deadline = time.monotonic() + self.isolation.timeout_s
        self._send(("complete", size))
        self._send(("request", kind, dict(meta or {}), settings))

    def result(self) -> IsolatedParse:
        """The parse's outcome, or an :class:`IngestError` (413 or 422) when the file is bad or
        the child ran out of memory or time or died."""
        if self._deadline is None:
            raise RuntimeError("complete() first")
        filename, isolation, child = self.filename, self.isolation, self._child
        result = None
        try:
            while result is None:
                left = self._deadline - time.monotonic()
                if left <= 0:
                    raise IngestError("Parse took too long", f"parsing {filename!r} took longer than {isolation.timeout_s:g} s "
                                      "(DDFS_PARSE_TIMEOUT_S); the file is too large or malformed", status=422)
                if self._results.poll(min(left, 0.5)):
                    try:
                        result = self._results.recv()
                    except EOFError:
                        result = ("died",)
                elif not child.is_alive() and not self._results.poll(0):
                    result = ("died",)
        finally:
            self.close()
        if result[0] == "ok":
            return IsolatedParse(result[1], result[2])
        if result[0] == "error":
            raise IngestError(result[1], result[2], status=result[3])
        if result[0] == "memory" or child.exitcode == -signal.SIGKILL:
            raise IngestError("Parse needs too much memory", f"parsing {filename!r} needs more than "
                              f"{isolation.memory_bytes / 2**20:.0f} MiB (DDFS_PARSE_MEMORY_MB)", status=413)
        code = child.exitcode
        how = f"signal {signal.Signals(-code).name}" if code is not None and code < 0 else f"exit status {code}"
        raise IngestError("Parser crashed", f"the importer for {filename!r} crashed on this file ({how}); the file is malformed", status=422)

    def close(self) -> None:
        """End the child (if it still runs) and release the pipes; safe to call twice."""
        if self._child.is_alive():
            self._child.kill()
        self._child.join(5)
        self._control.close()
        self._results.close()


def parse_file_isolated(
    path: pathlib.Path, *, filename: str, kind: str, meta: Mapping[str, Any] | None = None, settings: Any = None,
    arrays_path: pathlib.Path, limits: IngestLimits = DEFAULT_LIMITS, isolation: Isolation = Isolation(),
    encode: Callable = raw_float64,
) -> IsolatedParse:
    """:func:`ddfs.ingest.parse_file` of a whole file in a child process (see :class:`ParseChild`);
    the payloads go to ``arrays_path``, which the caller removes."""
    path = pathlib.Path(path)
    child = ParseChild(path, filename=filename, arrays_path=arrays_path, limits=limits, isolation=isolation, encode=encode)
    try:
        child.complete(path.stat().st_size, kind, meta, settings)
        return child.result()
    finally:
        child.close()
