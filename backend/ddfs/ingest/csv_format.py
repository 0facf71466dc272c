"""Delimited text (CSV, semicolon, tab, spaces; vendor text exports) -> RawTable.

How the file is read is its :class:`~ddfs.ingest.text_plan.TextPlan`, found from the first
``limits.max_header_bytes`` (1 MiB by default: a preamble, a header of hundreds of columns and the
first data rows fit) under the given import settings. The body then goes to pandas' C parser with
every numeric column typed float64, reading from where the data starts, so there is no per-cell
Python. Only when that parse fails, or leaves NaN that may come from a short row, does the slow
diagnosis walk the file row by row to name the line and column.

Encodings: a BOM (UTF-8, UTF-16) decides; else UTF-8 when the head is UTF-8, else Windows-1252;
or the ``encoding`` setting. Undecodable bytes later in the file are a 422 naming the byte offset.
"""

from __future__ import annotations

import codecs
import csv
import io
import pathlib
import warnings
from typing import Any, Mapping

import numpy as np
import pandas as pd

from .errors import IngestError
from .kinds import AXIS_KINDS, KindSpec
from .limits import DEFAULT_LIMITS, IngestLimits
from .received import ReceivedFile
from .settings import ImportSettings
from .table import RawTable
from .text_plan import TextPlan, is_number, plan_text
from .validate import resolve_names

_CHUNK = 1 << 20


def undecodable_offset(path: pathlib.Path, encoding: str, start: int) -> tuple[int, bytes] | None:
    """Byte offset and bytes of the first undecodable sequence, or None when the file decodes."""
    decoder = codecs.getincrementaldecoder(encoding)()
    fed = start
    with path.open("rb") as fh:
        fh.seek(start)
        while True:
            chunk = fh.read(_CHUNK)
            final = not chunk
            pending = len(decoder.getstate()[0])
            try:
                decoder.decode(chunk, final)
            except UnicodeDecodeError as exc:
                offset = fed - pending + exc.start
                return offset, exc.object[exc.start : exc.end]
            if final:
                return None
            fed += len(chunk)


def _encoding_error(path: pathlib.Path, encoding: str, start: int) -> IngestError | None:
    hit = undecodable_offset(path, encoding, start)
    if hit is None:
        return None
    offset, bad = hit
    return IngestError(
        "Wrong encoding",
        f"byte {bad[:4]!r} at offset {offset} is not valid {encoding.upper()}; choose the file's encoding in the import "
        "settings (e.g. 'cp1252' or 'latin-1'), or save the file as UTF-8",
    )


def _head(path: pathlib.Path, limits: IngestLimits, received: ReceivedFile | None) -> tuple[bytes, bool]:
    if received is not None:
        return received.head(limits.max_header_bytes)
    with path.open("rb") as fh:
        head = fh.read(limits.max_header_bytes)
        return head, not fh.read(1)


def read_csv(path: pathlib.Path, *, kind: KindSpec, meta: Mapping[str, Any], settings: ImportSettings = ImportSettings(),
             limits: IngestLimits = DEFAULT_LIMITS, received: ReceivedFile | None = None) -> RawTable:
    """Read a delimited text file; see the module docstring for the rules.

    With ``received`` (a parse child reading an upload while it arrives) ``kind``, ``meta`` and
    ``settings`` are not used: the body is tokenized as it streams in, under the request's hint,
    and read again from the whole file only when the final request reads it differently (other
    settings, a text axis column) or when a failure might come from the hint."""
    if received is None:
        return _read(path, _Request(kind, meta, settings), limits)[0]
    hint = received.hint()
    request = _Request(*hint) if hint is not None else _Request(None, {}, ImportSettings())
    try:
        table, plan = _read(path, request, limits, received=received)
    except IngestError:
        if hint is not None and received.request() == hint:
            raise  # the request it was read under: the failure stands
        table = plan = None
    final = _Request(*received.request())
    if table is not None and final.plan(*_head(path, limits, received), limits) == plan:
        return table
    received.wait_complete()
    return _read(path, final, limits)[0]


class _Request:
    """The part of an upload's request that decides how its body is read."""

    def __init__(self, kind: KindSpec | None, meta: Mapping[str, Any], settings: ImportSettings) -> None:
        self.kind, self.meta, self.settings = kind, meta, settings

    def plan(self, head: bytes, at_eof: bool, limits: IngestLimits) -> tuple[TextPlan, tuple[str, ...]]:
        """The text plan, and the columns read as text (an axis column of y1/y2 labels). ``kind``
        None (not known yet) reads every column as a number."""
        plan = plan_text(head, at_eof, self.settings, self.kind, limits)
        if self.kind is None or self.kind.name not in AXIS_KINDS:
            return plan, ()
        mapped = resolve_names(list(plan.names), self.kind, self.meta)
        return plan, tuple(n for n in plan.names if mapped[n] == "axis")


def _read(path: pathlib.Path, request: _Request, limits: IngestLimits,
          received: ReceivedFile | None = None) -> tuple[RawTable, tuple[TextPlan, tuple[str, ...]]]:
    head, at_eof = _head(path, limits, received)
    plan, text_cols = planned = request.plan(head, at_eof, limits)
    if not any(ln.strip() for ln in io.StringIO(_rest_of_head(head, plan, at_eof))):
        if not at_eof:
            raise IngestError("Header too large", f"the header block and the first data row do not fit in the first "
                              f"{limits.max_header_bytes // 1024} KiB (DDFS_MAX_HEADER_KB)", status=413)
        raise IngestError("No data", f"the file has a header ({', '.join(plan.names[:20])}) but no data rows")
    if received is not None and plan.encoding != "utf-8":
        received.wait_complete()  # pandas decodes other encodings from the file's start only
        received = None
    frame = _parse_body(path, plan, text_cols, received)
    columns = {n: frame[n].to_numpy() for n in plan.names}
    del frame
    for n in text_cols:
        columns[n] = np.asarray(columns[n], dtype=object)
    # A short row leaves NaN; a sum is the cheapest whole-column test (NaN propagates).
    if any(not np.isfinite(v.sum()) for n, v in columns.items() if n not in text_cols):
        problem = _Diagnosis(path, plan, text_cols, received).run(ragged_only=True)
        if problem:
            raise problem
    meta_out: dict[str, Any] = {}
    if plan.comments:
        meta_out["csv"] = {"comments": list(plan.comments)}
    notes = [f"column {old!r} appears again in the header; the repeat is named {new!r}" for old, new in plan.numbered]
    table = RawTable("csv", columns, dict(zip(plan.names, plan.units)), meta_out, notes, plan.locate,
                     settings=plan.settings, detected=plan.detected)
    return table, planned


def _rest_of_head(head: bytes, plan: TextPlan, at_eof: bool) -> str:
    """The head's text from the first data line on (empty when no data line is complete)."""
    body = head[plan.data_offset:]
    text = codecs.getincrementaldecoder(plan.encoding)().decode(body, at_eof)
    return text if at_eof else text[: text.rfind("\n") + 1]


def _parse_body(path: pathlib.Path, plan: TextPlan, text_cols: tuple[str, ...], received: ReceivedFile | None) -> pd.DataFrame:
    dtypes: dict[str, Any] = {n: np.float64 for n in plan.names}
    for n in text_cols:
        dtypes[n] = str
    sep = r"\s+" if plan.delimiter == " " else plan.delimiter
    options = dict(sep=sep, header=None, names=list(plan.names), dtype=dtypes, decimal=plan.decimal, engine="c", index_col=False,
                   skip_blank_lines=True)
    try:
        with warnings.catch_warnings():
            # pandas only warns when rows hold more fields than the header names, and drops
            # the extra ones: here that is an error, never silent data loss.
            warnings.simplefilter("error", pd.errors.ParserWarning)
            # A whole file is read by path (pandas' fastest I/O route; skiprows counts raw lines,
            # blank ones included, as the plan does); a file still arriving from where its data starts.
            if received is not None:
                with received.stream(plan.data_offset) as body:
                    return pd.read_csv(body, encoding=plan.encoding, **options)
            encoding = "utf-16" if plan.encoding.startswith("utf-16") and plan.bom else plan.encoding
            return pd.read_csv(path, skiprows=plan.data_line, encoding=encoding, **options)
    except pd.errors.ParserWarning as exc:
        raise IngestError("Ragged rows", f"data rows hold more fields than the header has columns ({len(plan.names)}: "
                          f"{', '.join(plan.names[:20])}); name every column in the header ({str(exc).splitlines()[0]})") from None
    except (ValueError, pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError, csv.Error) as exc:
        raise _Diagnosis(path, plan, text_cols, received).run() or IngestError(
            "Unreadable CSV", f"the CSV body could not be parsed: {exc}") from None


class _Diagnosis:
    """The slow walk over the body that names the first bad line and column."""

    def __init__(self, path: pathlib.Path, plan: TextPlan, text_cols, received: ReceivedFile | None = None) -> None:
        self.path, self.plan, self.text_cols, self.received = path, plan, set(text_cols), received

    def _rows(self, stream):
        if self.plan.delimiter == " ":
            return (line.split() for line in stream)
        return csv.reader(stream, delimiter=self.plan.delimiter)

    def run(self, *, ragged_only: bool = False) -> IngestError | None:
        """The first ragged row or non-numeric cell (or encoding error) as an IngestError."""
        if self.received is not None:
            self.received.wait_complete()  # the walk reads the whole file
        plan = self.plan
        problem = _encoding_error(self.path, plan.encoding, plan.data_offset)
        if problem:
            return problem
        n = len(plan.names)
        with self.path.open("rb") as fh:
            fh.seek(plan.data_offset)
            stream = io.TextIOWrapper(fh, encoding=plan.encoding, newline="")
            for k, row in enumerate(self._rows(stream)):
                line = plan.first_line_no + k
                if not row or (len(row) == 1 and not row[0].strip()):
                    continue
                if len(row) == n + 1 and not row[-1].strip():
                    row = row[:-1]
                if len(row) != n:
                    return IngestError("Ragged row", f"line {line} has {len(row)} field(s) but the header has {n} ({', '.join(plan.names)})")
                if ragged_only:
                    continue
                for name, cell in zip(plan.names, row):
                    if name in self.text_cols or not cell.strip():
                        continue
                    if not is_number(cell) or (plan.decimal == "." and "," in cell):
                        return IngestError("Non-numeric cell", f"line {line}, column {name!r}: {cell.strip()[:40]!r} is not a number")
        return None
