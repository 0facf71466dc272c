"""The one writer of every CSV the product serves: a dataset's channels, a job's view tables
and reports, the paper's reproduction.

UTF-8, comma-separated, ``\\r\\n`` line ends (RFC 4180: the :mod:`csv` module quotes a cell
holding any character of the line end, so a lone ``\\r`` in a name cannot break a row), quoted
where a cell needs it. Floats are written with the shortest ``repr`` that round-trips
float64, so reading the file back gives the same numbers. A text cell that a spreadsheet
would run as a formula (it starts with ``= + - @``, a tab or a line break: OWASP's "CSV
Injection") gets a leading ``'``; a plain number written as text (``-1.5``) is left as it is.
Channel names, units, mode names and notes come from uploaded files and users, so every text
cell goes through that rule, whoever wrote it.
"""

from __future__ import annotations

import csv
import io
import re
from typing import Any, Iterable, Iterator, Sequence

import numpy as np
import pandas as pd

__all__ = ["FORMULA_START", "column_blocks_csv", "columns_csv", "neutralise_formula", "rows_csv"]

#: What spreadsheets read as the start of a formula (OWASP, "CSV Injection").
FORMULA_START = ("=", "+", "-", "@", "\t", "\r", "\n")
_PLAIN_NUMBER = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")
LINE_END = "\r\n"


def neutralise_formula(cell: str) -> str:
    """``cell`` with a leading ``'`` when a spreadsheet would take it for a formula; a plain
    number (``-1.5``) is left as it is."""
    if cell.startswith(FORMULA_START) and not _PLAIN_NUMBER.match(cell):
        return "'" + cell
    return cell


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return neutralise_formula(str(value))


def rows_csv(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A table given row by row: numbers as numbers, ``None`` empty, anything else as text
    (neutralised)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator=LINE_END)
    writer.writerow([neutralise_formula(str(h)) for h in header])
    writer.writerows([_cell(v) for v in row] for row in rows)
    return buffer.getvalue()


def columns_csv(header: Sequence[str], columns: Sequence[np.ndarray]) -> bytes:
    """Numeric columns of one length (a dataset's channels), as UTF-8 bytes; only the header
    is text (:func:`column_blocks_csv` of one block)."""
    return b"".join(column_blocks_csv(header, [columns]))


def column_blocks_csv(header: Sequence[str], blocks: Iterable[Sequence[np.ndarray]]) -> Iterator[bytes]:
    """Numeric columns whose rows come a block at a time (each block one array per column, all
    of one length), as UTF-8 bytes: the header, then each block's rows, so that the text of a
    long record is never whole in memory. Written by pandas, whose float formatting is
    ``repr``'s and many times faster than a row loop for millions of values; the bytes are the
    same however the rows are split into blocks."""
    names = [neutralise_formula(str(h)) for h in header]
    first = True
    for columns in blocks:
        lengths = {len(c) for c in columns}
        if len(lengths) > 1:
            raise ValueError(f"columns differ in length, cannot write one CSV table: {sorted(lengths)}")
        frame = pd.DataFrame({j: np.asarray(c) for j, c in enumerate(columns)}, copy=False)
        buffer = io.StringIO()
        frame.to_csv(buffer, index=False, header=names if first else False, lineterminator=LINE_END)
        first = False
        yield buffer.getvalue().encode("utf-8")
    if first:  # no rows: the header alone
        yield rows_csv(header, []).encode("utf-8")
