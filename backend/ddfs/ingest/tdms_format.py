"""NI TDMS (npTDMS) -> RawTable: the channels of one group.

``meta["group"]`` picks the group when the file has several. The sample interval comes
from the channels' ``wf_increment`` property; when the group has no time channel and the
kind needs one, ``time = wf_start_offset + k * wf_increment`` is synthesised from it.
Units come from each channel's ``unit_string`` property.
"""

from __future__ import annotations

import pathlib
from typing import Any, Mapping

import numpy as np

from .errors import IngestError
from .limits import DEFAULT_LIMITS, IngestLimits
from .kinds import KindSpec
from .table import RawTable, jsonable
from .validate import resolve_names


def _check_declared(path: pathlib.Path, limits: IngestLimits) -> None:
    """Channel count and lengths, and the text of the properties (which go to ``meta``), from
    the segments' metadata, before any data is read. A file whose metadata cannot be read is
    refused here: without it nothing bounds the full read."""
    from nptdms import TdmsFile

    try:
        metadata = TdmsFile.read_metadata(str(path))
        groups = metadata.groups()
        channels = [c for g in groups for c in g.channels()]
        lengths = [len(c) for c in channels]
        holders = [metadata, *groups, *channels]
        text = sum(len(str(k)) + len(str(v)) for h in holders for k, v in h.properties.items())
    except Exception as exc:  # noqa: BLE001 - any failure to read the metadata is a corrupt file
        raise IngestError("Corrupt TDMS", f"npTDMS could not read the file's metadata ({type(exc).__name__}: {exc}), so its "
                          "declared size cannot be checked; it is not read") from None
    limits.check_samples(lengths, what="the TDMS file")
    limits.check_decoded(8.0 * sum(lengths), what="the TDMS file")
    limits.check_text(text, what="the TDMS file's properties")


def read_tdms(path: pathlib.Path, *, kind: KindSpec, meta: Mapping[str, Any], limits: IngestLimits = DEFAULT_LIMITS) -> tuple[RawTable, float | None]:
    """Read one TDMS group; returns the table and the sample rate from ``wf_increment`` (Hz) or None."""
    from nptdms import TdmsFile

    with path.open("rb") as fh:
        if fh.read(4) != b"TDSm":
            raise IngestError("Corrupt TDMS", "the file does not start with the TDMS lead-in 'TDSm'")
    _check_declared(path, limits)
    import logging

    class _Complaints(logging.Handler):
        def __init__(self):
            super().__init__(logging.WARNING)
            self.messages: list[str] = []

        def emit(self, record):
            self.messages.append(record.getMessage())

    complaints = _Complaints()
    nptdms_log = logging.getLogger("nptdms")
    nptdms_log.addHandler(complaints)
    try:
        tdms = TdmsFile.read(str(path))
        groups = tdms.groups()
    except Exception as exc:  # npTDMS raises ValueError, struct.error, EOFError, KeyError... on bad bytes
        raise IngestError("Corrupt TDMS", f"npTDMS could not read the file: {type(exc).__name__}: {exc}") from None
    finally:
        nptdms_log.removeHandler(complaints)
    # npTDMS reads what it can of a truncated file and only logs it: here that is an error.
    truncated = [m for m in complaints.messages if "less data than expected" in m or "truncat" in m.lower()]
    if truncated:
        raise IngestError("Corrupt TDMS", f"the file is truncated ({truncated[0]})")
    names = [g.name for g in groups]
    if not groups:
        raise IngestError("Corrupt TDMS", "npTDMS read no groups from the TDMS file: it is empty, truncated or corrupt")
    wanted = meta.get("group")
    if wanted is not None:
        if wanted not in names:
            raise IngestError("Unknown group", f"meta.group {wanted!r} is not in the file; groups: {', '.join(names)}")
        group = tdms[wanted]
    elif len(groups) == 1:
        group = groups[0]
    else:
        raise IngestError("Several groups", f"the TDMS file has groups {', '.join(map(repr, names))}; choose one with meta.group")
    warnings: list[str] = []
    columns: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    increments: set[float] = set()
    offsets: set[float] = set()
    properties: dict[str, Any] = {}
    try:
        for ch in group.channels():
            data = ch[:]
            if data.dtype.kind not in "fiu":
                warnings.append(f"TDMS channel {ch.name!r} of type {data.dtype} is not numeric; skipped")
                continue
            columns[ch.name] = np.asarray(data, dtype=np.float64)
            units[ch.name] = str(ch.properties.get("unit_string", "") or "")
            if "wf_increment" in ch.properties:
                increments.add(float(ch.properties["wf_increment"]))
                offsets.add(float(ch.properties.get("wf_start_offset", 0.0)))
            properties[ch.name] = jsonable(dict(ch.properties))
    except Exception as exc:
        raise IngestError("Corrupt TDMS", f"npTDMS could not read the channel data: {type(exc).__name__}: {exc}") from None
    if not columns:
        raise IngestError("No data", f"TDMS group {group.name!r} has no numeric channels")
    lengths = {n: len(v) for n, v in columns.items()}
    if len(set(lengths.values())) > 1:
        raise IngestError("Ragged channels", "channels of one dataset must have the same length; "
                          + ", ".join(f"{n}: {k}" for n, k in lengths.items()))
    rate = None
    file_meta: dict[str, Any] = {"tdms": {"group": group.name, "groups": names,
                                          "group_properties": jsonable(dict(group.properties)),
                                          "file_properties": jsonable(dict(tdms.properties)),
                                          "channel_properties": properties}}
    if len(increments) > 1:
        warnings.append(f"channels have different wf_increment values {sorted(increments)}; no sample rate taken from them")
    elif increments:
        (dt,) = increments
        if dt > 0:
            rate = 1.0 / dt
            mapped = resolve_names(list(columns), kind, meta)
            needs_time = any("time" in layout for layout in kind.layouts)
            if needs_time and "time" not in mapped.values():
                n = next(iter(lengths.values()))
                columns = {"time": min(offsets) + dt * np.arange(n, dtype=np.float64), **columns}
                units = {"time": "s", **units}
                warnings.append(f"time channel built from wf_increment = {dt!r} s")
            elif "time" in mapped.values():
                rate = None  # an explicit time channel wins; its spacing is checked
    return RawTable("tdms", columns, units, file_meta, warnings), rate
