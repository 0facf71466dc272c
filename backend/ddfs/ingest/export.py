"""Measurement -> CSV bytes, for the download-as-CSV endpoint.

The header is ``name [unit]`` (just ``name`` when dimensionless); the bytes are written by
the product's one CSV writer (:mod:`ddfs.ingest.csv_writer`: shortest round-trip floats, so
``parse_file`` of the output gives back the same numbers, and formula cells neutralised).
"""

from __future__ import annotations

from typing import Iterable

from ddfs.science.measurement import Measurement

from .csv_writer import columns_csv


def measurement_to_csv(measurement: Measurement) -> bytes:
    """UTF-8 CSV (comma-separated, ``\\r\\n`` line ends) of every channel of ``measurement``.

    Raises
    ------
    ValueError
        When channels differ in length (a CSV table needs one row count).
    """
    lengths = {c.name: c.length for c in measurement.channels}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"channels differ in length, cannot write one CSV table: {lengths}")
    return columns_csv(csv_header(measurement.channels), [c.values for c in measurement.channels])


def csv_header(channels: Iterable) -> list[str]:
    """The CSV header cells of ``channels`` (anything with ``name`` and ``unit``: a
    measurement's channels or a stored dataset's): ``name [unit]``, or ``name`` when
    dimensionless."""
    return [f"{c.name} [{c.unit}]" if c.unit else c.name for c in channels]
