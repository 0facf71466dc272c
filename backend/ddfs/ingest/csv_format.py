"""Delimited text (CSV, semicolon, tab) -> RawTable.

Fast path: the header block (comment lines, the header row, an optional units row) is read
and sniffed in Python from the first ``limits.max_header_bytes`` (1 MiB by default: a header
of thousands of columns fits, and its column count is checked before any data is parsed); the body goes to pandas' C parser with every
numeric column typed float64, reading from a binary handle positioned after the header, so
there is no per-cell Python. Only when that parse fails, or leaves NaN that may come from a
short row, does the slow diagnosis walk the file row by row to name the line and column.

Encodings: UTF-8 (with or without BOM) by default, UTF-16 when the file starts with its
BOM, or ``meta["encoding"]`` when given. Undecodable bytes are a 422 naming the byte offset.
"""

from __future__ import annotations

import codecs
import csv
import io
import pathlib
import re
import warnings
from typing import Any, Mapping

import numpy as np
import pandas as pd

from .errors import IngestError
from .kinds import AXIS_KINDS, KindSpec
from .limits import DEFAULT_LIMITS, IngestLimits
from .received import ReceivedFile
from .table import RawTable
from .units import parse_unit
from .validate import resolve_names

_HEADER_UNIT = re.compile(r"^(?P<name>.*?)\s*(?:\[(?P<b>[^\]]*)\]|\((?P<p>[^()]*(?:\([^()]*\)[^()]*)*)\))\s*$")
_DECIMAL_COMMA = re.compile(r"^[+-]?\d+,\d+(?:[eE][+-]?\d+)?$")
_CHUNK = 1 << 20
_LINES = re.compile(r"[^\n]*\n|[^\n]+$")


def _encoding_of(head: bytes, meta: Mapping[str, Any]) -> tuple[str, int]:
    """(codec for the body, BOM length)."""
    if meta.get("encoding"):
        name = str(meta["encoding"])
        try:
            codecs.lookup(name)
        except LookupError:
            raise IngestError("Bad metadata", f"meta.encoding {name!r} is not a known text encoding") from None
        return name, 0
    if head.startswith(codecs.BOM_UTF8):
        return "utf-8", 3
    if head.startswith(codecs.BOM_UTF16_LE):
        return "utf-16-le", 2
    if head.startswith(codecs.BOM_UTF16_BE):
        return "utf-16-be", 2
    return "utf-8", 0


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
        f"byte {bad[:4]!r} at offset {offset} is not valid {encoding.upper()}; save the file as UTF-8 "
        "(UTF-8 with BOM and UTF-16 with BOM are also read) or give meta.encoding (e.g. 'cp1252')",
    )


def _split_unit(cell: str) -> tuple[str, str]:
    m = _HEADER_UNIT.match(cell)
    if m and m.group("name"):
        unit = m.group("b") if m.group("b") is not None else m.group("p")
        # "acc(1)" and "acc(2)" are names, not "acc" in units "1" and "2": parentheses count as
        # a unit after a space ("temp (degC)") or when the unit is one we know ("force(N)").
        spaced = cell[: cell.index("(")].endswith(" ") if "(" in cell else False
        if m.group("b") is not None or (not unit.strip().isdigit() and (spaced or parse_unit(unit.strip()) is not None)):
            return m.group("name").strip(), unit.strip()
    return cell.strip(), ""


def _is_number(cell: str, decimal: str) -> bool:
    text = cell.strip()
    if decimal == ",":
        text = text.replace(",", ".")
    try:
        float(text)
    except ValueError:
        return False
    return True


def _sniff_delimiter(line: str) -> str:
    counts = {d: line.count(d) for d in ("\t", ";", ",")}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] else ","


def read_csv(path: pathlib.Path, *, kind: KindSpec, meta: Mapping[str, Any], limits: IngestLimits = DEFAULT_LIMITS,
             received: ReceivedFile | None = None) -> RawTable:
    """Read a delimited text file; see the module docstring for the rules.

    With ``received`` (a parse child reading an upload while it arrives) ``kind`` and ``meta``
    are not used: the body is tokenized as it streams in, under the request's hint, and read
    again from the whole file only when the final request reads it differently (another
    encoding, a text axis column) or when a failure might come from the hint."""
    if received is None:
        return _read(path, kind, meta, limits)[0]
    hint = received.hint() or (None, {})
    try:
        table, plan = _read(path, *hint, limits, received=received)
    except IngestError:
        if received.request() == hint:
            raise  # the request it was read under: the failure stands
        table = plan = None
    final = received.request()
    if table is not None and _plan(received.head(limits.max_header_bytes)[0], list(table.columns), *final) == plan:
        return table
    received.wait_complete()
    return _read(path, *final, limits)[0]


def _plan(head: bytes, names: list[str], kind: KindSpec | None, meta: Mapping[str, Any]) -> tuple[str, int, tuple[str, ...]]:
    """How the request reads the body: (encoding, BOM length, the axis columns read as text).
    ``kind`` None (not known yet) reads every column as a number."""
    encoding, bom = _encoding_of(head, meta)
    if kind is None:
        return encoding, bom, ()
    mapped = resolve_names(names, kind, meta)
    return encoding, bom, tuple(n for n in names if mapped[n] == "axis" and kind.name in AXIS_KINDS)


def _read(path: pathlib.Path, kind: KindSpec | None, meta: Mapping[str, Any], limits: IngestLimits,
          received: ReceivedFile | None = None) -> tuple[RawTable, tuple]:
    if received is not None:
        head, at_eof = received.head(limits.max_header_bytes)
    else:
        with path.open("rb") as fh:
            head = fh.read(limits.max_header_bytes)
            at_eof = not fh.read(1)
    if not head.strip():
        raise IngestError("Empty file", "the file is empty")
    encoding, bom = _encoding_of(head, meta)
    decoder = codecs.getincrementaldecoder(encoding)()
    try:
        text = decoder.decode(head[bom:], at_eof)
    except UnicodeDecodeError:
        raise _encoding_error(path, encoding, bom) from None
    if "\x00" in text:
        raise IngestError("Wrong encoding", "the file contains NUL characters: it is binary, or UTF-16 without a BOM")
    if re.search(r"\r(?!\n)", text):
        raise IngestError("Unsupported line ends", "the file ends lines with a carriage return (CR) alone, as old Mac "
                          "software does; save it with LF or CRLF line ends")
    # Split on "\n" only (as pandas does), keeping the ends so byte offsets can be rebuilt.
    lines = _LINES.findall(text)
    if not at_eof and lines:
        lines = lines[:-1]  # may be cut by the window
    if not at_eof and not any(ln.strip() and not ln.lstrip().startswith("#") for ln in lines):
        raise IngestError("Header too large", f"no header row ends within the first {limits.max_header_bytes // 1024} KiB "
                          "(DDFS_MAX_HEADER_KB); the comment lines and the header row must fit in it", status=413)
    comments: list[str] = []
    i = 0
    while i < len(lines) and (not lines[i].strip() or lines[i].lstrip().startswith("#")):
        if lines[i].strip():
            comments.append(lines[i].strip().lstrip("#").strip())
        i += 1
    if i == len(lines):
        raise IngestError("Empty file", "the file holds no header row (only blank or '#' comment lines)")
    header_line = lines[i]
    if header_line.count('"') % 2:
        raise IngestError("Line break in a header cell", f"a quoted header cell spans several lines ({header_line.strip()[:60]!r}...); "
                          "put each column name (and its [unit]) on the header line")
    delimiter = _sniff_delimiter(header_line)
    header = next(csv.reader([header_line], delimiter=delimiter))
    if header and header[-1].strip() == "" and len(header) > 1:
        header = header[:-1]  # trailing delimiter
    limits.check_channels(len(header), what=f"the header row ({header[0][:20]!r}, ...)")
    names, units = [], []
    for j, cell in enumerate(header):
        name, unit = _split_unit(cell)
        names.append(name or f"column_{j + 1}")
        units.append(unit)
    # Numbers in the first row mean there is no header at all (checked before duplicates: a
    # header-less export repeats values, which would read as "duplicate column").
    if all(_is_number(n, ".") or _is_number(n, ",") for n in names):
        raise IngestError("Missing header", f"the first row ({header_line.strip()[:80]!r}) is numbers; a header row with column names "
                          "(and units in brackets, e.g. 'frequency [Hz]') is required. A header-less FRF is read in the text FRF format: "
                          "one complex value per line, e.g. (1.5-0.2j), in a .txt file with kind 'frf' and meta.frequency_step (Hz)")
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise IngestError("Duplicate column", f"column name(s) {', '.join(map(repr, dupes))} appear more than once in the header")
    i += 1
    data_rows = [ln for ln in lines[i:] if ln.strip()]
    first = next(csv.reader([data_rows[0]], delimiter=delimiter)) if data_rows else []
    decimal = "."
    # A decimal comma shows in any of the first rows (0 is written without one), with ";" or
    # tab as the separator.
    if delimiter in (";", "\t") and any(_DECIMAL_COMMA.match(c.strip())
                                         for row in csv.reader(data_rows[:20], delimiter=delimiter) for c in row):
        decimal = ","
    units_row = False
    if first and not any(_is_number(c, decimal) for c in first if c.strip()):
        cells = [c.strip().strip("[]()") for c in first]
        known = [c for c in cells if c and parse_unit(c) is not None]
        if known and len(known) * 2 >= len([c for c in cells if c]):
            units_row = True
            units = [(cells[j] if j < len(cells) and cells[j] else units[j]) for j in range(len(names))]
            while i < len(lines) and not lines[i].strip():
                i += 1
            i += 1
            data_rows = data_rows[1:]
            if data_rows:
                first = next(csv.reader([data_rows[0]], delimiter=delimiter))
                if delimiter in (";", "\t") and any(_DECIMAL_COMMA.match(c.strip())
                                                     for row in csv.reader(data_rows[:20], delimiter=delimiter) for c in row):
                    decimal = ","
    if not data_rows and not at_eof:
        raise IngestError("Header too large", f"the header block and the first data row do not fit in the first "
                          f"{limits.max_header_bytes // 1024} KiB (DDFS_MAX_HEADER_KB)", status=413)
    if not data_rows:
        raise IngestError("No data", f"the file has a header ({', '.join(names[:20])}) but no data rows")
    data_start = bom + len("".join(lines[:i]).encode(encoding))
    first_line_no = i + 1  # 1-based line number of the first data line (blank lines counted)

    plan = _plan(head, names, kind, meta)
    text_cols = list(plan[2])
    if received is not None and encoding != "utf-8":
        received.wait_complete()  # pandas decodes other encodings from the file's start only
        received = None
    dtypes: dict[str, Any] = {n: np.float64 for n in names}
    for n in text_cols:
        dtypes[n] = str

    def locate(index: int) -> str:
        return f"data row {index + 1} (line {first_line_no + index})"

    meta_out: dict[str, Any] = {"csv": {"delimiter": delimiter, "decimal": decimal, "encoding": encoding + ("-sig" if bom and encoding == "utf-8" else ""), "units_row": units_row}}
    if comments:
        meta_out["csv"]["comments"] = comments
    ctx = _Context(path, encoding, data_start, first_line_no, delimiter, decimal, names, text_cols, received)
    # A whole file is read by path (pandas' fastest I/O route; skiprows counts raw lines, blank
    # ones included, exactly as ``lines`` does); a file still arriving from where its data starts.
    options = dict(sep=delimiter, header=None, names=names, dtype=dtypes, decimal=decimal, engine="c", index_col=False,
                   skip_blank_lines=True)
    try:
        with warnings.catch_warnings():
            # pandas only warns when rows hold more fields than the header names, and drops
            # the extra ones: here that is an error, never silent data loss.
            warnings.simplefilter("error", pd.errors.ParserWarning)
            if received is not None:
                with received.stream(data_start) as body:
                    frame = pd.read_csv(body, encoding=encoding, **options)
            else:
                frame = pd.read_csv(path, skiprows=i, encoding="utf-16" if encoding.startswith("utf-16") and bom else encoding,
                                    **options)
    except pd.errors.ParserWarning as exc:
        raise IngestError("Ragged rows", f"data rows hold more fields than the header has columns ({len(names)}: "
                          f"{', '.join(names[:20])}); name every column in the header ({str(exc).splitlines()[0]})") from None
    except (ValueError, pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError, csv.Error) as exc:
        raise ctx.diagnose() or IngestError("Unreadable CSV", f"the CSV body could not be parsed: {exc}") from None
    columns = {n: frame[n].to_numpy() for n in names}
    del frame
    for n in text_cols:
        columns[n] = np.asarray(columns[n], dtype=object)
    # A short row leaves NaN; a sum is the cheapest whole-column test (NaN propagates).
    if any(not np.isfinite(v.sum()) for n, v in columns.items() if n not in text_cols):
        problem = ctx.diagnose(ragged_only=True)
        if problem:
            raise problem
    return RawTable("csv", columns, dict(zip(names, units)), meta_out, [], locate), plan


class _Context:
    """What the slow diagnosis needs to re-walk the body."""

    def __init__(self, path, encoding, start, first_line_no, delimiter, decimal, names, text_cols, received=None):
        self.path, self.encoding, self.start = path, encoding, start
        self.first_line_no, self.delimiter, self.decimal = first_line_no, delimiter, decimal
        self.names, self.text_cols, self.received = names, set(text_cols), received

    def diagnose(self, *, ragged_only: bool = False) -> IngestError | None:
        """The first ragged row or non-numeric cell (or encoding error) as an IngestError."""
        if self.received is not None:
            self.received.wait_complete()  # the walk reads the whole file
        problem = _encoding_error(self.path, self.encoding, self.start)
        if problem:
            return problem
        n = len(self.names)
        with self.path.open("rb") as fh:
            fh.seek(self.start)
            stream = io.TextIOWrapper(fh, encoding=self.encoding, newline="")
            for k, row in enumerate(csv.reader(stream, delimiter=self.delimiter)):
                line = self.first_line_no + k
                if not row or (len(row) == 1 and not row[0].strip()):
                    continue
                if len(row) == n + 1 and not row[-1].strip():
                    row = row[:-1]
                if len(row) != n:
                    return IngestError("Ragged row", f"line {line} has {len(row)} field(s) but the header has {n} ({', '.join(self.names)})")
                if ragged_only:
                    continue
                for name, cell in zip(self.names, row):
                    if name in self.text_cols or not cell.strip():
                        continue
                    if not _is_number(cell, self.decimal):
                        return IngestError("Non-numeric cell", f"line {line}, column {name!r}: {cell.strip()[:40]!r} is not a number")
        return None
