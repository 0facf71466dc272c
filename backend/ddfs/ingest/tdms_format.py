"""NI TDMS (npTDMS) -> RawTable: the channels of one group.

The ``group`` setting (or ``meta["group"]``) picks the group when the file has several; without
it the first group that holds a numeric channel is read (a detected setting), and a warning
names the others, which the import step offers as the setting's choices. The
clock comes from the channels' ``wf_increment`` and ``wf_start_offset`` properties: when the
group has no time channel and the kind needs one, the layout step builds
``time = wf_start_offset + k * wf_increment`` from it, which needs every channel to start at
the same offset (channels that start apart are refused: one dataset has one time axis). Units
come from each channel's ``unit_string`` property. The channels are read as npTDMS reads them:
scaled where the file says how, DAQmx raw data without scaling information as its raw integers
(with a warning), complex channels as ``<name>_re``/``<name>_im``, timestamps as seconds from
the first one; strings are skipped with a warning.
"""

from __future__ import annotations

import logging
import pathlib
import struct
from typing import Any, Mapping

import numpy as np

from .errors import IngestError
from .limits import DEFAULT_LIMITS, IngestLimits
from .kinds import KindSpec
from .settings import ImportSettings
from .table import RawTable, jsonable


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


def read_tdms(path: pathlib.Path, *, kind: KindSpec, meta: Mapping[str, Any], settings: ImportSettings = ImportSettings(),
              limits: IngestLimits = DEFAULT_LIMITS) -> RawTable:
    """Read one TDMS group, with its clock (``time_step``, ``time_start``) from ``wf_increment``."""
    with path.open("rb") as fh:
        if fh.read(4) != b"TDSm":
            raise IngestError("Corrupt TDMS", "the file does not start with the TDMS lead-in 'TDSm'")
    _check_declared(path, limits)
    tdms, complaints = _read_whole(path)
    notes = _check_complete(path, complaints)
    groups = tdms.groups()
    names = [g.name for g in groups]
    if not groups:
        raise IngestError("Corrupt TDMS", "npTDMS read no groups from the TDMS file: it is empty, truncated or corrupt")
    group, picked = _pick_group(tdms, names, settings)
    warnings: list[str] = list(notes) + ([picked] if picked else [])
    columns: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    clocks: dict[str, tuple[float, float]] = {}
    properties: dict[str, Any] = {}
    try:
        for ch in group.channels():
            values = _channel_values(ch, warnings)
            unit = str(ch.properties.get("unit_string", "") or "")
            for name, (v, own_unit) in values.items():
                columns[name] = v
                units[name] = own_unit if own_unit is not None else unit
                if "wf_increment" in ch.properties:
                    clocks[name] = (float(ch.properties["wf_increment"]), float(ch.properties.get("wf_start_offset", 0.0)))
            if values:
                properties[ch.name] = jsonable(dict(ch.properties))
    except IngestError:
        raise
    except Exception as exc:
        raise IngestError("Corrupt TDMS", f"npTDMS could not read the channel data: {type(exc).__name__}: {exc}") from None
    if not columns:
        raise IngestError("No data", f"TDMS group {group.name!r} has no numeric channels"
                          + (f" ({'; '.join(warnings)})" if warnings else ""))
    lengths = {n: len(v) for n, v in columns.items()}
    if len(set(lengths.values())) > 1:
        raise IngestError("Ragged channels", "channels of one dataset must have the same length; "
                          + ", ".join(f"{n}: {k}" for n, k in lengths.items()))
    file_meta: dict[str, Any] = {"tdms": {"group": group.name, "groups": names,
                                          "group_properties": jsonable(dict(group.properties)),
                                          "file_properties": jsonable(dict(tdms.properties)),
                                          "channel_properties": properties}}
    step, start, problem = _clock(clocks)
    if problem:
        warnings.append(problem)
    return RawTable("tdms", columns, units, file_meta, warnings, settings=settings.with_detected(group=group.name),
                    detected=settings.detected(("group",)), time_step=step, time_start=start, clock_error=problem,
                    choices={"group": names})


class _Complaints(logging.Handler):
    """npTDMS's warnings while it reads (it logs what it repairs instead of raising)."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def _read_whole(path: pathlib.Path):
    from nptdms import TdmsFile

    complaints = _Complaints()
    nptdms_log = logging.getLogger("nptdms")
    nptdms_log.addHandler(complaints)
    try:
        tdms = TdmsFile.read(str(path))
        tdms.groups()
    except Exception as exc:  # npTDMS raises ValueError, struct.error, EOFError, KeyError... on bad bytes
        raise IngestError("Corrupt TDMS", f"npTDMS could not read the file: {type(exc).__name__}: {exc}") from None
    finally:
        nptdms_log.removeHandler(complaints)
    return tdms, complaints.messages


_LEAD_IN = struct.Struct("<4sIIQQ")
_UNSET_LENGTH = 0xFFFFFFFFFFFFFFFF
_BIG_ENDIAN_TOC = 1 << 6


def last_segment_length(path: pathlib.Path) -> str:
    """How the last segment's lead-in gives its length: ``"set"`` (within the file),
    ``"unset"`` (all ones: the writer stopped before it could write it, as LabVIEW does when it
    crashes, and the data runs to the end of the file) or ``"beyond"`` (past the end: truncated)."""
    size = path.stat().st_size
    position = 0
    with path.open("rb") as fh:
        while position + _LEAD_IN.size <= size:
            fh.seek(position)
            tag, toc, _version, next_offset, _raw_offset = _LEAD_IN.unpack(fh.read(_LEAD_IN.size))
            if tag not in (b"TDSm", b"TDSh"):
                return "set"  # npTDMS has said what it made of the bytes
            if toc & _BIG_ENDIAN_TOC:
                next_offset = struct.unpack(">Q", struct.pack("<Q", next_offset))[0]
            if next_offset == _UNSET_LENGTH:
                return "unset"
            position += _LEAD_IN.size + next_offset
            if position > size:
                return "beyond"
    return "set"


def _check_complete(path: pathlib.Path, complaints: list[str]) -> list[str]:
    """npTDMS reads what it can of a truncated file and only logs it: here that is an error,
    unless the last segment's length was never written (its data then runs to the end of the
    file, and npTDMS reads it whole, up to its last complete row). Returns the warnings."""
    short = [m for m in complaints if "less data than expected" in m or "truncat" in m.lower()]
    partial = [m for m in complaints if "not a multiple" in m or "Cropping" in m]
    if short and last_segment_length(path) != "unset":
        raise IngestError("Corrupt TDMS", f"the file is truncated ({short[0]})")
    notes = ["the last TDMS segment's length was never written (the writer stopped before it could, as when LabVIEW "
             "crashes); its data was read to the end of the file, as npTDMS reads it"] if short else []
    return notes + [f"npTDMS: {m}" for m in partial]


def _pick_group(tdms, names: list[str], settings: ImportSettings):
    """The group to read and, when the file has several and none was given, the warning that
    says which was taken: the first with a numeric channel (a logger's first task; groups of
    text or timestamps alone, such as a file's notes, are passed over)."""
    wanted = settings.group if settings.is_given("group") else None
    if wanted is not None:
        if wanted not in names:
            raise IngestError("Unknown group", f"group {wanted!r} (meta.group or the group setting) is not in the file; "
                              f"groups: {', '.join(names)}")
        return tdms[wanted], None
    groups = tdms.groups()
    if len(groups) == 1:
        return groups[0], None
    numeric = [g for g in groups if any(_numeric(ch) for ch in g.channels())]
    if not numeric:
        raise IngestError("No data", f"none of the TDMS file's groups {', '.join(map(repr, names))} has a numeric channel")
    chosen = numeric[0]
    others = ", ".join(repr(n) for n in names if n != chosen.name)
    return chosen, (f"the TDMS file has {len(names)} groups; group {chosen.name!r} was read (the first with numeric channels), "
                    f"not {others}: choose another with the group setting")


def _numeric(channel) -> bool:
    dtype = getattr(channel, "dtype", None)
    return dtype is not None and np.dtype(dtype).kind in "iufcb"


def _channel_values(ch, warnings: list[str]) -> dict[str, tuple[np.ndarray, str | None]]:
    """The channel's values as float64 columns (two for a complex channel, none for text), each
    with its own unit where the channel's ``unit_string`` does not apply (None where it does)."""
    try:
        data = ch[:]
    except ValueError as exc:
        if "scaling" not in str(exc).lower():
            raise
        raw = ch.read_data(scaled=False)
        buffers = raw if isinstance(raw, dict) else {0: raw}
        warnings.append(f"TDMS channel {ch.name!r} holds DAQmx raw data without scaling information ({exc}); "
                        "stored as the raw integers, unscaled")
        # counts, not the unit_string's volts
        if len(buffers) == 1:
            return {ch.name: (np.asarray(next(iter(buffers.values())), dtype=np.float64), "")}
        return {f"{ch.name}#{k}": (np.asarray(v, dtype=np.float64), "") for k, v in buffers.items()}
    data = np.asarray(data)
    if data.dtype.kind in "fiub":
        return {ch.name: (np.asarray(data, dtype=np.float64), None)}
    if data.dtype.kind == "c":
        warnings.append(f"TDMS channel {ch.name!r} is complex: stored as {ch.name}_re and {ch.name}_im")
        return {f"{ch.name}_re": (data.real.astype(np.float64), None), f"{ch.name}_im": (data.imag.astype(np.float64), None)}
    if data.dtype.kind == "M" and data.size:
        seconds = (data - data[0]) / np.timedelta64(1, "ns") * 1e-9
        warnings.append(f"TDMS channel {ch.name!r} holds timestamps: stored as seconds from its first, {data[0]}")
        return {ch.name: (np.asarray(seconds, dtype=np.float64), "s")}
    warnings.append(f"TDMS channel {ch.name!r} of type {data.dtype} is not numeric; skipped")
    return {}


def _clock(clocks: dict[str, tuple[float, float]]) -> tuple[float | None, float | None, str | None]:
    """(time step s, start s, why there is none) from the channels' waveform properties."""
    if not clocks:
        return None, None, None
    increments = sorted({dt for dt, _ in clocks.values()})
    if len(increments) > 1:
        return None, None, (f"channels have different wf_increment values {increments}; no sample rate taken from them")
    offsets = {name: start for name, (_, start) in clocks.items()}
    if len(set(offsets.values())) > 1:
        shown = ", ".join(f"{n}: {t!r} s" for n, t in offsets.items())
        return None, None, (f"channels start at different times (wf_start_offset {shown}); one dataset has one time axis, "
                            "so no time channel is built from them: upload channels that start together, or a time channel")
    dt = increments[0]
    if dt <= 0:
        return None, None, f"wf_increment {dt!r} s gives no sample rate"
    return dt, next(iter(offsets.values())), None
