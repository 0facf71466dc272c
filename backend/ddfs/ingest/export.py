"""Measurement -> CSV bytes, for the download-as-CSV endpoint.

The header is ``name [unit]`` (just ``name`` when dimensionless), values are written with
the shortest repr that round-trips float64, so ``parse_file`` of the output gives back the
same numbers. A header cell that a spreadsheet would run as a formula (it starts with
``= + - @``, a tab or a CR, OWASP's CSV-injection rule) gets a leading ``'``.
"""

from __future__ import annotations

import io
import re

import pandas as pd

from ddfs.science.measurement import Measurement


#: What spreadsheets read as the start of a formula (OWASP, "CSV Injection").
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")
_PLAIN_NUMBER = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")


def neutralise_formula(cell: str) -> str:
    """``cell`` with a leading ``'`` when a spreadsheet would take it for a formula; a plain
    number (``-1.5``) is left as it is."""
    if cell.startswith(FORMULA_START) and not _PLAIN_NUMBER.match(cell):
        return "'" + cell
    return cell


def measurement_to_csv(measurement: Measurement) -> bytes:
    """UTF-8 CSV (comma-separated, ``\\n`` line ends) of every channel of ``measurement``.

    Raises
    ------
    ValueError
        When channels differ in length (a CSV table needs one row count).
    """
    lengths = {c.name: c.length for c in measurement.channels}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"channels differ in length, cannot write one CSV table: {lengths}")
    header = [neutralise_formula(f"{c.name} [{c.unit}]" if c.unit else c.name) for c in measurement.channels]
    frame = pd.DataFrame({h: c.values for h, c in zip(header, measurement.channels)}, copy=False)
    buffer = io.StringIO()
    frame.to_csv(buffer, index=False, lineterminator="\n")
    return buffer.getvalue().encode("utf-8")
