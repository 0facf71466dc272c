"""How a delimited text file is read: its :class:`TextPlan`, found from the file's first bytes.

Spreadsheet and acquisition tools read a text export the same way: the encoding (a byte-order
mark, else UTF-8 if the bytes are UTF-8, else Windows-1252), the delimiter (the one that splits
the last lines into the same number of fields), where the data starts (the first of the lines
that are numbers in the numeric columns), the header (the line just above the data with as many
fields and no number among them, also when it is a ``#`` comment), a units row between them, a
preamble of any lines above, the decimal separator (a decimal comma in any data cell), and the
column names (from the header, numbered where one repeats, or from the kind when there is no
header). Each step is a function of its own below, and each one takes the given setting instead
of detecting it (:class:`ddfs.ingest.settings.ImportSettings`).

The plan is what the body reader needs (:mod:`ddfs.ingest.csv_format`) and what the import
step's preview shows; ``plan.settings`` gives the settings it stands for and
``plan.detected`` which of them were detected.
"""

from __future__ import annotations

import codecs
import csv
import itertools
import re
from collections import Counter
from dataclasses import dataclass
from typing import Sequence

from .errors import IngestError
from .kinds import KindSpec
from .limits import DEFAULT_LIMITS, IngestLimits
from .settings import ColumnSetting, ImportSettings
from .units import looks_like_unit, parse_unit

_HEADER_UNIT = re.compile(r"^(?P<name>.*?)\s*(?:\[(?P<b>[^\]]*)\]|\((?P<p>[^()]*(?:\([^()]*\)[^()]*)*)\))\s*$")
_NUMBER = re.compile(r"^[+-]?(?:\d+(?:[.,]\d*)?|[.,]\d+)(?:[eE][+-]?\d+)?$|^[+-]?(?:nan|inf|infinity)$", re.IGNORECASE)
_DECIMAL_COMMA = re.compile(r"^[+-]?\d*,\d+(?:[eE][+-]?\d+)?$")
#: Delimiters in the order a tie is broken: tab and semicolon before comma, since a decimal comma
#: splits a semicolon-separated line into more comma fields.
_DELIMITER_ORDER = ("\t", ";", ",", "|", " ")
_COMMENT_PREFIXES = ("#", "%", "//")
#: Lines whose fields decide the delimiter and the numeric columns: the last ones of the head
#: (in a long file, data for certain).
TAIL_LINES = 50
#: A line starts the data when it and the next ones (up to this many) are data rows.
DATA_RUN = 5
#: Data rows looked at for the decimal separator.
DECIMAL_ROWS = 200
#: Rows of each text file (after its data starts) that the import step's preview shows.
PREVIEW_ROWS = 20


@dataclass(frozen=True)
class TextPlan:
    """How the body of one text file is read.

    Attributes
    ----------
    encoding : str
        Codec of the body (after the BOM).
    bom : int
        Bytes of byte-order mark at the start.
    delimiter : str
        ``","``, ``";"``, ``"\\t"``, ``"|"``, or ``" "`` for runs of spaces and tabs.
    decimal : str
        ``"."`` or ``","``.
    skip_lines : int
        Lines before the header (before the data when there is no header).
    comment_prefix : str
        What starts a comment line of the preamble (``""``: none).
    header, units_row : bool
        Whether a header line names the columns, and a line of units follows it.
    names, units : tuple of str
        Each column's name (unique) and unit, in file order.
    data_line : int
        0-based index of the first data line; ``data_offset`` its byte offset.
    trailing_delimiter : bool
        Every line ends with a delimiter (its empty last field is not a column).
    comments : tuple of str
        The preamble's lines (comment prefixes removed), for the dataset's metadata.
    numbered : tuple of (str, str)
        Repeated header names and the numbered name each repeat was given.
    settings : ImportSettings
        The text settings this plan stands for (the given ones as given).
    detected : tuple of str
        The settings that were detected.
    """

    encoding: str
    bom: int
    delimiter: str
    decimal: str
    skip_lines: int
    comment_prefix: str
    header: bool
    units_row: bool
    names: tuple[str, ...]
    units: tuple[str, ...]
    data_line: int
    data_offset: int
    trailing_delimiter: bool
    comments: tuple[str, ...]
    numbered: tuple[tuple[str, str], ...]
    settings: ImportSettings
    detected: tuple[str, ...]

    @property
    def first_line_no(self) -> int:
        """1-based line number of the first data line (blank lines counted)."""
        return self.data_line + 1

    def locate(self, index: int) -> str:
        return f"data row {index + 1} (line {self.first_line_no + index})"


TEXT_SETTINGS = ("encoding", "delimiter", "decimal", "skip_lines", "comment_prefix", "header", "units_row", "columns")


# -- step 1: the encoding ------------------------------------------------------------------
def choose_encoding(head: bytes, given: ImportSettings) -> tuple[str, int]:
    """(codec of the body, BOM length): a BOM wins over a given encoding of the same family."""
    for bom, name in ((codecs.BOM_UTF8, "utf-8"), (codecs.BOM_UTF16_LE, "utf-16-le"), (codecs.BOM_UTF16_BE, "utf-16-be")):
        if head.startswith(bom):
            if given.is_given("encoding") and not _same_family(given.encoding, name):
                return given.encoding, 0  # the user says these bytes are text in another encoding
            return name, len(bom)
    if given.is_given("encoding"):
        name = codecs.lookup(given.encoding).name
        return ("utf-8" if name == "utf-8-sig" else given.encoding), 0
    if _utf16_without_bom(head):
        return ("utf-16-le" if head[1:2] == b"\x00" else "utf-16-be"), 0
    try:
        codecs.getincrementaldecoder("utf-8")().decode(head, False)
        return "utf-8", 0
    except UnicodeDecodeError:
        # Not UTF-8: the 8-bit code page of the Windows PCs that write most lab exports (a
        # superset of Latin-1's printable characters); bytes it leaves undefined read as Latin-1.
        return ("cp1252" if _decodes(head, "cp1252") else "latin-1"), 0


def _same_family(a: str, b: str) -> bool:
    return codecs.lookup(a).name.replace("-sig", "").split("-")[:2] == codecs.lookup(b).name.split("-")[:2]


def _decodes(data: bytes, encoding: str) -> bool:
    try:
        data.decode(encoding)
    except UnicodeDecodeError:
        return False
    return True


def _utf16_without_bom(head: bytes) -> bool:
    """Text of ASCII characters in UTF-16 has a NUL in every other byte."""
    sample = head[:4096]
    if len(sample) < 8:
        return False
    even, odd = sample[0::2], sample[1::2]
    return max(even.count(0) / len(even), odd.count(0) / len(odd)) > 0.4 and min(even.count(0), odd.count(0)) == 0


def decode_head(head: bytes, encoding: str, bom: int, at_eof: bool) -> str:
    """The head as text (a multi-byte character cut by the window's end is left out)."""
    try:
        text = codecs.getincrementaldecoder(encoding)().decode(head[bom:], at_eof)
    except UnicodeDecodeError as exc:
        raise IngestError("Wrong encoding", f"byte {exc.object[exc.start:exc.start + 4]!r} at offset {bom + exc.start} is not valid "
                          f"{encoding.upper()}; choose the file's encoding (e.g. 'cp1252', 'latin-1', 'utf-16')") from None
    if "\x00" in text:
        raise IngestError("Wrong encoding", "the file contains NUL characters: it is binary, or UTF-16 without a BOM "
                          "(choose the encoding 'utf-16')")
    return text


# -- step 2: line ends ---------------------------------------------------------------------
def check_line_ends(text: str, at_eof: bool) -> None:
    """A carriage return that ends no line (not followed by LF) is an old Mac line end. A CR
    as the very last character of a window that is not the whole file may be followed by its
    LF just beyond the window: that is the window's edge, not the file's line end."""
    edge = 0 if at_eof or not text.endswith("\r") else 1
    if text.count("\r") - edge == text.count("\r\n"):  # counted in C: the usual case costs no regex
        return
    lone = re.search(r"\r(?!\n)", text)
    line = text.count("\n", 0, lone.start()) + 1
    raise IngestError("Unsupported line ends", f"line {line} ends with a carriage return (CR) alone, as old Mac software "
                      "does; save the file with LF or CRLF line ends")


# -- step 3: lines -------------------------------------------------------------------------
def head_lines(text: str, at_eof: bool, first: int | None = None) -> list[str]:
    """The head's complete lines, with their ends (split on LF only, as pandas does); with
    ``first``, only the first ones (up to that many) when the text holds more."""
    parts = text.split("\n") if first is None else text.split("\n", first)
    if first is not None and len(parts) == first + 1:
        return [part + "\n" for part in parts[:-1]]
    lines = [part + "\n" for part in parts[:-1]]
    if at_eof and parts[-1]:
        lines.append(parts[-1])  # a last line without its line end; in a window, the part cut by its edge is left out
    return lines


def split_fields(line: str, delimiter: str) -> list[str]:
    """The fields of one line (quotes removed)."""
    if delimiter == " ":
        return line.split()
    return next(csv.reader([line.rstrip("\r\n")], delimiter=delimiter), [])


def is_number(cell: str) -> bool:
    """A number with either decimal separator (``1.5``, ``1,5``, ``-2e-3``, ``nan``)."""
    return bool(_NUMBER.match(cell.strip()))


def _blank(line: str) -> bool:
    return not line.strip()


def _comment(line: str, prefix: str) -> bool:
    return bool(prefix) and line.lstrip().startswith(prefix)


# -- step 4: the delimiter -----------------------------------------------------------------
def _is_comment(line: str) -> bool:
    return line.lstrip().startswith(_COMMENT_PREFIXES)


def tail_lines(text: str, at_eof: bool) -> list[str]:
    """The last :data:`TAIL_LINES` complete lines of the text that are neither blank nor
    comments, found from its end without splitting the whole of it."""
    window = 4096
    while True:
        part = text[-window:]
        lines = head_lines(part, at_eof)
        if window < len(text) and lines:
            lines = lines[1:]  # the first may be cut by the window
        found = _tail(lines)
        if len(found) == TAIL_LINES or window >= len(text):
            return found
        window *= 4


def _tail(lines: Sequence[str]) -> list[str]:
    """The last :data:`TAIL_LINES` lines that are neither blank nor comments (read from the end)."""
    out: list[str] = []
    for ln in reversed(lines):
        if ln.strip() and not _is_comment(ln):
            out.append(ln)
            if len(out) == TAIL_LINES:
                break
    return out[::-1]


def choose_delimiter(tail: Sequence[str], given: ImportSettings) -> str:
    """The delimiter that splits the most of the last lines (``tail``) into the same number (>1)
    of fields; on a tie, tab, then semicolon, comma, vertical bar, spaces."""
    if given.is_given("delimiter"):
        return given.delimiter
    best, best_score = ",", (0, 0)
    for d in _DELIMITER_ORDER:
        counts = Counter(len(split_fields(ln, d)) for ln in tail)
        if not counts:
            continue
        fields, agreeing = max(counts.items(), key=lambda kv: (kv[1], kv[0]))
        score = (agreeing, fields) if fields > 1 else (0, 0)
        if score[0] > best_score[0]:
            best, best_score = d, score
    return best


# -- step 5: where the data starts, and what is above it ---------------------------------------
@dataclass(frozen=True)
class _Block:
    width: int                     # columns of a data row
    numeric: tuple[bool, ...]      # which columns hold numbers
    trailing: bool                 # every data row ends with a delimiter (an empty last field that is no column)


def data_block(tail: Sequence[str], delimiter: str) -> _Block:
    """Width and numeric columns of the data, from the file's last rows: those of the most
    common field count that run on to the end of the head, each with a number in it (a header
    or units row above them ends the run). A column is numeric when every cell of it there is
    a number or empty: a column of ``y1``/``y2`` labels is not, nor one with a bad cell (whose
    line the parse then names)."""
    rows = [split_fields(ln, delimiter) for ln in tail]
    if not rows:
        raise IngestError("Empty file", "the file holds no data rows (only blank or comment lines)")
    fields = Counter(len(r) for r in rows).most_common(1)[0][0]
    run: list[list[str]] = []
    for r in reversed(rows):
        if not any(is_number(c) for c in r):
            break
        if len(r) == fields:  # a short or long data row is the parse's to report
            run.append(r)
    trailing = fields > 1 and all(not r[-1].strip() for r in run)
    width = fields - trailing
    numeric = tuple(any(r[j].strip() for r in run) and all(is_number(r[j]) for r in run if r[j].strip()) for j in range(width))
    return _Block(width, numeric, trailing)


def is_data_row(line: str, delimiter: str, block: _Block) -> bool:
    """A line of the block's fields whose numeric columns hold numbers (or nothing)."""
    if _blank(line):
        return False
    fields = split_fields(line, delimiter)
    if len(fields) != block.width + block.trailing and not (block.trailing and len(fields) == block.width):
        return False
    cells = fields[: block.width]
    numbers = [is_number(c) for c in cells]
    return any(numbers) and all(n or not c.strip() or not numeric for c, n, numeric in zip(cells, numbers, block.numeric))


def first_data_line(lines: Sequence[str], delimiter: str, block: _Block, prefix: str, start: int = 0) -> int:
    """Index of the first line from which the data runs on: a data row, with at least half of
    the :data:`DATA_RUN` non-blank lines after it data rows too (a bad cell or a short row in
    the data is the parse's to report, with its line). A header-like line just after it moves
    the start below that header (a row of numbers in a preamble, above the real header)."""
    def rows_from(i: int):
        return (j for j in range(i, len(lines)) if lines[j].strip() and not _comment(lines[j], prefix))

    for i in rows_from(start):
        if not is_data_row(lines[i], delimiter, block):
            continue
        after = list(itertools.islice(rows_from(i + 1), DATA_RUN))
        if 2 * sum(is_data_row(lines[j], delimiter, block) for j in after) < len(after):
            continue
        header_below = next((m for m, j in enumerate(after) if _header_like(_cells(lines[j], delimiter, prefix, block.width))), None)
        if header_below is not None and not _header_like(_cells(lines[_previous(lines, i)], delimiter, prefix, block.width)
                                                         if _previous(lines, i) is not None else None):
            return first_data_line(lines, delimiter, block, prefix, after[header_below] + 1)
        return i
    raise IngestError("No data", f"no line of the file is a row of {block.width} numbers split by {_delimiter_name(delimiter)}; "
                      "choose the delimiter and the lines to skip")


def _delimiter_name(delimiter: str) -> str:
    from .settings import DELIMITERS

    return DELIMITERS.get(delimiter, repr(delimiter))


def _previous(lines: Sequence[str], index: int) -> int | None:
    i = index - 1
    while i >= 0 and _blank(lines[i]):
        i -= 1
    return i if i >= 0 else None


def _strip_prefix(line: str, prefix: str) -> str:
    text = line.lstrip()
    return text[len(prefix):] if prefix and text.startswith(prefix) else line


def _cells(line: str, delimiter: str, prefix: str, width: int) -> list[str] | None:
    """The fields of a header-like line of ``width`` fields (comment prefix removed), or None."""
    fields = split_fields(_strip_prefix(line, prefix), delimiter)
    if len(fields) == width + 1 and not fields[-1].strip():
        fields = fields[:-1]
    return fields if len(fields) == width else None


def _header_like(cells: list[str] | None) -> bool:
    return cells is not None and any(c.strip() for c in cells) and not any(is_number(c) for c in cells)


def _units_like(cells: list[str] | None) -> bool:
    if cells is None:
        return False
    filled = [c.strip().strip("[]()") for c in cells if c.strip()]
    return bool(filled) and 2 * sum(looks_like_unit(c) for c in filled) >= len(filled)


def choose_comment_prefix(lines: Sequence[str], data_line: int, given: ImportSettings) -> str:
    if given.is_given("comment_prefix"):
        return given.comment_prefix
    above = [ln.lstrip() for ln in lines[:data_line] if not _blank(ln)]
    return next((p for p in _COMMENT_PREFIXES if any(ln.startswith(p) for ln in above)), "")


@dataclass(frozen=True)
class _Layout:
    skip_lines: int
    header_line: int | None
    units_line: int | None
    data_line: int


def find_layout(lines: Sequence[str], delimiter: str, block: _Block, given: ImportSettings) -> tuple[_Layout, str]:
    """Where the header, the units row and the data are; and the comment prefix."""
    if given.is_given("skip_lines"):
        return _given_layout(lines, delimiter, block, given)
    prefix = given.comment_prefix if given.is_given("comment_prefix") else ""
    data = first_data_line(lines, delimiter, block, prefix)
    prefix = choose_comment_prefix(lines, data, given)
    above = _previous(lines, data)
    header = units = None
    if given.value("header", lambda: True) and above is not None:
        cells = _cells(lines[above], delimiter, prefix, block.width)
        two_above = _previous(lines, above)
        cells_two = _cells(lines[two_above], delimiter, prefix, block.width) if two_above is not None else None
        wants_units = given.value("units_row", lambda: _units_like(cells) and _header_like(cells_two) and not _units_like(cells_two))
        if wants_units and two_above is not None and cells is not None:
            header, units = two_above, above
        elif _header_like(cells) or (given.is_given("header") and cells is not None):
            header = above
        elif given.is_given("header"):
            raise IngestError("No header", f"line {above + 1} ({lines[above].strip()[:60]!r}) does not have the "
                              f"{block.width} fields of the data rows, so it cannot be their header")
    if header is None and above is not None and delimiter != " ":
        _refuse_short_header(lines, above, data, delimiter, prefix, block)
    skip = header if header is not None else data
    return _Layout(skip, header, units, data), prefix


def _refuse_short_header(lines: Sequence[str], above: int, data: int, delimiter: str, prefix: str, block: _Block) -> None:
    """A line of names just above the data, with another number of fields than the data rows,
    is a header that does not fit them: reading the file without it would drop its names."""
    fields = split_fields(_strip_prefix(lines[above], prefix), delimiter)
    if len(fields) > 1 and fields[-1].strip() == "":
        fields = fields[:-1]
    if len(fields) >= 2 and len(fields) != block.width and _header_like(fields):
        which = "more" if block.width > len(fields) else "fewer"
        raise IngestError("Ragged rows", f"the header (line {above + 1}) names {len(fields)} columns but the data rows "
                          f"(line {data + 1}) hold {block.width} fields, {which} fields than the header; name every column in "
                          "the header, or set the lines to skip and the column names in the import settings")


def _given_layout(lines: Sequence[str], delimiter: str, block: _Block, given: ImportSettings) -> tuple[_Layout, str]:
    skip = given.skip_lines
    if skip >= len(lines):
        raise IngestError("No data", f"the file has {len(lines)} lines in its first part; {skip} are to be skipped")
    prefix = given.comment_prefix if given.is_given("comment_prefix") else ""
    i = skip
    while i < len(lines) and _blank(lines[i]):
        i += 1
    cells = _cells(lines[i], delimiter, prefix, block.width) if i < len(lines) else None
    header = given.value("header", lambda: _header_like(cells))
    header_line = i if header else None
    nxt = i + 1 if header else i
    while nxt < len(lines) and _blank(lines[nxt]):
        nxt += 1
    units_cells = _cells(lines[nxt], delimiter, prefix, block.width) if header and nxt < len(lines) else None
    units = header and given.value("units_row", lambda: _units_like(units_cells))
    units_line = nxt if units else None
    data = nxt + 1 if units else nxt
    if not given.is_given("comment_prefix"):
        prefix = choose_comment_prefix(lines, data, given)
    return _Layout(skip, header_line, units_line, data), prefix


# -- step 6: the decimal separator -----------------------------------------------------------
def choose_decimal(lines: Sequence[str], data_line: int, delimiter: str, given: ImportSettings) -> str:
    """``","`` when any of the first data cells is written with a decimal comma (0 is written
    without one, so all the rows looked at count, not the first)."""
    if given.is_given("decimal"):
        return given.decimal
    rows = (split_fields(ln, delimiter) for ln in lines[data_line: data_line + DECIMAL_ROWS] if not _blank(ln))
    return "," if any(_DECIMAL_COMMA.match(c.strip()) for row in rows for c in row) else "."


# -- step 7: column names and units -----------------------------------------------------------
def split_unit(cell: str) -> tuple[str, str]:
    """``"force [N]"``, ``"temp (degC)"``, ``"force(N)"`` -> (name, unit); ``"acc(1)"`` is a name."""
    m = _HEADER_UNIT.match(cell)
    if m and m.group("name"):
        unit = m.group("b") if m.group("b") is not None else m.group("p")
        # "acc(1)" and "acc(2)" are names, not "acc" in units "1" and "2": parentheses count as
        # a unit after a space ("temp (degC)") or when the unit is one we know ("force(N)").
        spaced = cell[: cell.index("(")].endswith(" ") if "(" in cell else False
        if m.group("b") is not None or (not unit.strip().isdigit() and (spaced or parse_unit(unit.strip()) is not None)):
            return m.group("name").strip(), unit.strip()
    return cell.strip(), ""


def number_repeats(names: Sequence[str]) -> tuple[list[str], list[tuple[str, str]]]:
    """Names made unique: the second ``force`` becomes ``force#2`` (as UFF records that repeat a
    DOF are named), and the pairs (name, new name) of each one renamed."""
    seen: Counter[str] = Counter()
    out, renamed = [], []
    taken = set(names)
    for name in names:
        seen[name] += 1
        if seen[name] == 1:
            out.append(name)
            continue
        k = seen[name]
        while f"{name}#{k}" in taken:
            k += 1
        new = f"{name}#{k}"
        taken.add(new)
        out.append(new)
        renamed.append((name, new))
    return out, renamed


def kind_names(kind: KindSpec | None, width: int) -> list[str]:
    """Names for the columns of a file without a header, from what the kind holds: an FRF's
    are frequency and Re/Im pairs, a time record's its layout's columns in order (``time``
    first); columns beyond those are ``column_<n>``."""
    if kind is None:
        return [f"column_{j + 1}" for j in range(width)]
    if kind.name == "frf":
        pairs = (width - 1) // 2
        names = ["frequency"]
        for k in range(1, pairs + 1):
            ch = "H" if pairs == 1 else f"H{k}"
            names += [f"{ch}_re", f"{ch}_im"]
    else:
        names = list(kind.layouts[0])
    names = names[:width]
    return names + [f"column_{j + 1}" for j in range(len(names), width)]


def column_names(lines: Sequence[str], layout: _Layout, delimiter: str, prefix: str, block: _Block,
                 kind: KindSpec | None, given: ImportSettings) -> tuple[list[str], list[str], list[tuple[str, str]]]:
    """(names, units, numbered repeats) of the columns."""
    width = block.width
    if layout.header_line is not None:
        cells = _cells(lines[layout.header_line], delimiter, prefix, width) or []
        split = [split_unit(c) for c in cells]
        names = [n or f"column_{j + 1}" for j, (n, _) in enumerate(split)]
        units = [u for _, u in split]
    else:
        names, units = kind_names(kind, width), [""] * width
    if layout.units_line is not None:
        row = _cells(lines[layout.units_line], delimiter, prefix, width) or []
        units = [(c.strip().strip("[]()").strip() or units[j]) for j, c in enumerate(row)]
    names, numbered = number_repeats(names)
    if given.is_given("columns") and given.columns is not None:
        if len(given.columns) != width:
            where = f"line {layout.data_line + 1}"
            raise IngestError("Bad import settings", f"the settings name {len(given.columns)} column(s) but the data rows have "
                              f"{width} ({where}: {lines[layout.data_line].strip()[:60]!r})")
        names = [c.name for c in given.columns]
        units = [c.unit for c in given.columns]
        numbered = []
    return names, units, numbered


# -- the plan ----------------------------------------------------------------------------------
def plan_text(head: bytes, at_eof: bool, given: ImportSettings, kind: KindSpec | None,
              limits: IngestLimits = DEFAULT_LIMITS) -> TextPlan:
    """The plan for a text file whose first bytes are ``head`` (``at_eof``: that is all of it).

    Raises
    ------
    IngestError
        When the head cannot be read as a table: its encoding, line ends, no data, a header
        that does not fit in the window, a column count over the limit.
    """
    if not head.strip():
        raise IngestError("Empty file", "the file is empty")
    return plan_lines(head, at_eof, given, kind, limits)[0]


#: Lines from the top of a head that the plan looks at first (a larger preamble makes it look at all).
FIRST_LINES = 4000


def plan_lines(head: bytes, at_eof: bool, given: ImportSettings, kind: KindSpec | None,
               limits: IngestLimits = DEFAULT_LIMITS) -> tuple[TextPlan, list[str]]:
    """:func:`plan_text`, and the lines of the head it looked at (from the top)."""
    if not head.strip():
        raise IngestError("Empty file", "the file is empty")
    encoding, bom = choose_encoding(head, given)
    text = decode_head(head, encoding, bom, at_eof)
    check_line_ends(text, at_eof)
    tail = tail_lines(text, at_eof)
    if not tail:
        if not at_eof:
            raise IngestError("Header too large", f"no data row starts within the first {limits.max_header_bytes // 1024} KiB "
                              "(DDFS_MAX_HEADER_KB); the preamble, the header row and the first data rows must fit in it", status=413)
        raise IngestError("Empty file", "the file holds no header or data row (only blank or comment lines)")
    delimiter = choose_delimiter(tail, given)
    block = data_block(tail, delimiter)
    if not any(block.numeric):
        raise IngestError("No data", f"the file holds no data rows: none of its lines is numbers ({tail[-1].strip()[:60]!r})")
    limits.check_channels(block.width, what=f"the data rows ({tail[-1].strip()[:20]!r}, ...)")
    lines = head_lines(text, at_eof, FIRST_LINES)
    try:
        layout, prefix = find_layout(lines, delimiter, block, given)
    except IngestError:
        if len(lines) < FIRST_LINES:
            raise
        lines = head_lines(text, at_eof)  # a preamble of thousands of lines
        layout, prefix = find_layout(lines, delimiter, block, given)
    decimal = choose_decimal(lines, layout.data_line, delimiter, given)
    names, units, numbered = column_names(lines, layout, delimiter, prefix, block, kind, given)
    if layout.header_line is not None and '"' in lines[layout.header_line] and lines[layout.header_line].count('"') % 2:
        raise IngestError("Line break in a header cell", f"a quoted header cell spans several lines ({lines[layout.header_line].strip()[:60]!r}...); "
                          "put each column name (and its [unit]) on the header line")
    comments = tuple(_strip_prefix(ln, prefix).strip() for ln in lines[: layout.skip_lines] if ln.strip())
    columns = tuple(ColumnSetting(n, u) for n, u in zip(names, units))
    settings = given.with_detected(encoding=encoding + ("-sig" if bom and encoding == "utf-8" else ""), delimiter=delimiter,
                                   decimal=decimal, skip_lines=layout.skip_lines, comment_prefix=prefix,
                                   header=layout.header_line is not None, units_row=layout.units_line is not None, columns=columns)
    data_offset = bom + len("".join(lines[: layout.data_line]).encode(encoding))
    plan = TextPlan(
        encoding=encoding, bom=bom, delimiter=delimiter, decimal=decimal, skip_lines=layout.skip_lines, comment_prefix=prefix,
        header=layout.header_line is not None, units_row=layout.units_line is not None, names=tuple(names), units=tuple(units),
        data_line=layout.data_line, data_offset=data_offset, trailing_delimiter=block.trailing, comments=comments,
        numbered=tuple(numbered), settings=settings, detected=given.detected(TEXT_SETTINGS),
    )
    return plan, lines


def preview_rows(head: bytes, plan: TextPlan, at_eof: bool, rows: int = PREVIEW_ROWS) -> list[list[str]]:
    """The first data rows of the head, split as the plan splits them (text cells, for the
    import step's table)."""
    text = decode_head(head, plan.encoding, plan.bom, at_eof)
    out = []
    for line in head_lines(text, at_eof)[plan.data_line:]:
        if _blank(line):
            continue
        out.append(split_fields(line, plan.delimiter)[: len(plan.names)])
        if len(out) == rows:
            break
    return out
