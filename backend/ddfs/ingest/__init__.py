"""Ingest: files on disk -> :class:`ddfs.science.measurement.Measurement`.

Knows file formats (CSV and text exports, TDMS, UFF 58/58b, LVM, MATLAB v5/v7.3, text FRFs), the dataset kinds
and their column rules; not the database or the web. Entry point::

    parsed = parse_file(path, filename="run3.csv", kind="friction", meta={"columns": {"Friction": "force"}})

Every problem with the input is an :class:`IngestError` (status 422, or 415 for formats
not accepted) whose ``title``/``detail`` name it.
"""

from __future__ import annotations

import pathlib
from typing import Any, Mapping

from .dataset import ParsedDataset
from .errors import IngestError
from .export import csv_header, measurement_to_csv
from .formats import ACCEPTED, FORMATS, HEAD_BYTES, FileFormat, detect_format, detect_format_of
from .kinds import KINDS, ColumnSpec, KindSpec
from .layout import lay_out, relevant_settings
from .limits import DEFAULT_LIMITS, IngestLimits
from .received import ReceivedFile
from .settings import ImportSettings, from_request
from .table import RawTable
from .validate import build_dataset, check_meta, kind_spec

__all__ = [
    "ACCEPTED", "FORMATS", "KINDS", "ColumnSpec", "FileFormat", "ImportSettings", "IngestError", "IngestLimits", "KindSpec",
    "ParsedDataset", "ReceivedFile", "checked_request", "csv_header", "detect_format", "measurement_to_csv", "parse_file",
    "parse_received",
]


def parse_file(
    path: pathlib.Path, *, filename: str, kind: str, meta: Mapping[str, Any] | None = None,
    settings: Mapping[str, Any] | ImportSettings | None = None, limits: IngestLimits = DEFAULT_LIMITS,
) -> ParsedDataset:
    """Read one uploaded file as a dataset of ``kind``.

    Parameters
    ----------
    path : pathlib.Path
        Where the bytes are (the caller's temporary or stored copy).
    filename : str
        The name the user gave the file; its extension selects the format (confirmed by
        the file's magic bytes; see :data:`FORMATS`).
    kind : str
        One of :data:`KINDS`.
    meta : mapping, optional
        Caller's metadata: ``columns`` (file name -> standard name), ``axis``, ``inputs``,
        ``outputs``, ``channel`` (text FRFs), ``Z_g``/``X_g`` (m), ...
    settings : mapping or ImportSettings, optional
        The import settings given (:mod:`ddfs.ingest.settings`); the others are detected. The
        older metadata keys ``encoding``, ``group``, ``frequency_step`` and ``frequency_start``
        are taken as settings too.
    limits : IngestLimits, optional
        What the file may cost; each importer checks what the file declares against it
        before reading the data.

    Returns
    -------
    ParsedDataset
        Its ``meta["import_settings"]`` says how the file was read: the format, every setting
        that decided it, and which of them were detected.

    Raises
    ------
    IngestError
        For every problem with the file or the metadata (never another exception for bad input).
    """
    spec, meta, given = checked_request(kind, meta, settings)
    path = pathlib.Path(path)
    fmt = detect_format(path, filename)
    raw = fmt.read(path, kind=spec, meta=meta, settings=given, filename=filename, limits=limits)
    return _finish(fmt, raw, spec, meta, given, limits)


def checked_request(kind: Any, meta: Any, settings: Any = None) -> tuple[KindSpec, dict[str, Any], ImportSettings]:
    """The kind's spec, the caller's metadata and the import settings, checked (an
    IngestError when any is bad)."""
    spec = kind_spec(kind)
    meta = check_meta(spec, meta)
    return spec, meta, from_request(settings, meta)


def parse_received(received: ReceivedFile, *, filename: str, limits: IngestLimits = DEFAULT_LIMITS) -> ParsedDataset:
    """:func:`parse_file` of an upload still arriving (see :mod:`ddfs.ingest.received`): a
    format whose reader streams (CSV) reads it as it comes, the others once it is whole. The
    request is taken from ``received``, which must check it with :func:`checked_request`."""
    fmt = detect_format_of(received.head(HEAD_BYTES)[0], filename)
    if fmt.streams:
        raw = fmt.read(received.path, kind=None, meta={}, settings=ImportSettings(), filename=filename, limits=limits,
                       received=received)
        spec, meta, given = received.request()
    else:
        spec, meta, given = received.request()
        received.wait_complete()
        raw = fmt.read(received.path, kind=spec, meta=meta, settings=given, filename=filename, limits=limits)
    return _finish(fmt, raw, spec, meta, given, limits)


def _finish(fmt: FileFormat, raw: RawTable, spec: KindSpec, meta: dict[str, Any], given: ImportSettings,
            limits: IngestLimits) -> ParsedDataset:
    """The layout step and the shared checks, and the record of how the file was read."""
    limits.check_samples([len(v) for v in raw.columns.values()])
    laid = lay_out(raw, given.over(raw.settings), spec, meta)
    parsed = build_dataset(laid.table, spec, meta, sample_rate_hint=laid.sample_rate_hint)
    parsed.meta["import_settings"] = import_record(fmt, laid.table, spec)
    limits.check_meta(parsed.meta)  # as it will be stored: the caller's merged with the file's
    return parsed


def import_record(fmt: FileFormat, table: RawTable, spec: KindSpec) -> dict[str, Any]:
    """How a file was read, as the dataset keeps it and the upload answers it: the format,
    the settings that decided it, the ones detected and the ones given."""
    names = relevant_settings(fmt.settings, spec, table.settings)
    values = table.settings.to_dict()
    return {"format": fmt.name, "settings": {n: values[n] for n in names},
            "detected": [n for n in names if n in table.detected or not table.settings.is_given(n)],
            "given": [n for n in names if table.settings.is_given(n)]}
