"""Ingest: files on disk -> :class:`ddfs.science.measurement.Measurement`.

Knows file formats (CSV, TDMS, UFF 58/58b, MATLAB v5/v7.3, text FRFs), the dataset kinds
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
from .export import measurement_to_csv
from .formats import ACCEPTED, FORMATS, HEAD_BYTES, FileFormat, detect_format, detect_format_of
from .kinds import KINDS, ColumnSpec, KindSpec
from .limits import DEFAULT_LIMITS, IngestLimits
from .received import ReceivedFile
from .validate import build_dataset, check_meta, kind_spec

__all__ = [
    "ACCEPTED", "FORMATS", "KINDS", "ColumnSpec", "FileFormat", "IngestError", "IngestLimits", "KindSpec", "ParsedDataset",
    "ReceivedFile", "checked_request", "detect_format", "measurement_to_csv", "parse_file", "parse_received",
]


def parse_file(
    path: pathlib.Path, *, filename: str, kind: str, meta: Mapping[str, Any] | None = None,
    limits: IngestLimits = DEFAULT_LIMITS,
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
        ``outputs``, ``group`` (TDMS), ``frequency_start``/``frequency_step``/``channel``
        (text FRFs), ``encoding`` (CSV), ``Z_g``/``X_g`` (m), ...
    limits : IngestLimits, optional
        What the file may cost; each importer checks what the file declares against it
        before reading the data.

    Returns
    -------
    ParsedDataset

    Raises
    ------
    IngestError
        For every problem with the file or the metadata (never another exception for bad input).
    """
    spec, meta = checked_request(kind, meta)
    path = pathlib.Path(path)
    raw, hint = detect_format(path, filename).read(path, kind=spec, meta=meta, filename=filename, limits=limits)
    return _built(raw, spec, meta, hint, limits)


def checked_request(kind: Any, meta: Any) -> tuple[KindSpec, dict[str, Any]]:
    """The kind's spec and the caller's metadata, checked (an IngestError when either is bad)."""
    spec = kind_spec(kind)
    return spec, check_meta(spec, meta)


def parse_received(received: ReceivedFile, *, filename: str, limits: IngestLimits = DEFAULT_LIMITS) -> ParsedDataset:
    """:func:`parse_file` of an upload still arriving (see :mod:`ddfs.ingest.received`): a
    format whose reader streams (CSV) reads it as it comes, the others once it is whole. The
    request is taken from ``received``, which must check it with :func:`checked_request`."""
    fmt = detect_format_of(received.head(HEAD_BYTES)[0], filename)
    if fmt.streams:
        raw, hint = fmt.read(received.path, kind=None, meta={}, filename=filename, limits=limits, received=received)
        spec, meta = received.request()
    else:
        spec, meta = received.request()
        received.wait_complete()
        raw, hint = fmt.read(received.path, kind=spec, meta=meta, filename=filename, limits=limits)
    return _built(raw, spec, meta, hint, limits)


def _built(raw, spec: KindSpec, meta: dict[str, Any], hint: float | None, limits: IngestLimits) -> ParsedDataset:
    """The dataset of a file read, its sizes checked: samples, and ``meta`` as it will be stored
    (the caller's merged with the file's)."""
    limits.check_samples([len(v) for v in raw.columns.values()])
    parsed = build_dataset(raw, spec, meta, sample_rate_hint=hint)
    limits.check_meta(parsed.meta)
    return parsed
