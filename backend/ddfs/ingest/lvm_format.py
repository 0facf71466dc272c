"""NI LabVIEW Measurement files (``.lvm``, the text format of NI's data loggers) -> RawTable,
through the field's own reader, ``lvm_read`` (its line parser: no pickle cache is read or written).

What the file's headers say is kept: each channel's unit (``Y_Unit_Label``; NI writes words such
as ``Volts`` and ``Newtons``), its clock (``X0``, ``Delta_X``), the decimal separator
(``Decimal_Separator``, a comma in many European installations) and the separator. The time is
the file's ``X_Value`` column (``X_Columns One``; with ``Multi``, one per channel, which must
agree), or else built from ``X0`` and ``Delta_X`` by the layout step (``X_Columns No``). A file of
several segments (one per write of the logger, each with its own header) gives one record: the
segments' rows one after the other, each segment's time starting at its own start time (its
``Date`` and ``Time`` fields, relative to the first segment's, plus its ``X0``), so that a gap
between two writes stays a gap. Channels that hold no sample (``Samples 0``) are left out, and so
is the ``Comment`` column (its texts go to ``meta["lvm"]["comments"]``).
"""

from __future__ import annotations

import pathlib
from datetime import datetime
from typing import Any, Mapping

import numpy as np

from .errors import IngestError
from .kinds import KindSpec
from .limits import DEFAULT_LIMITS, IngestLimits
from .settings import ImportSettings
from .table import RawTable, jsonable
from .text_plan import choose_encoding, decode_head

_X = "X_Value"
_COMMENT = "Comment"
#: Header keys of the file kept in ``meta["lvm"]``.
_FILE_KEYS = ("Writer_Version", "Reader_Version", "Separator", "Decimal_Separator", "Multi_Headings", "X_Columns", "Time_Pref",
              "Operator", "Description", "Project", "Date", "Time")


def _float(value: Any) -> float | None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if np.isfinite(v) else None


def _start(segment: Mapping[str, Any], decimal: str) -> datetime | None:
    """A segment's start time from its first channel's ``Date`` and ``Time`` fields."""
    try:
        date, time = segment["Date"][0], segment["Time"][0].replace(decimal, ".")
        whole, _, fraction = time.partition(".")
        return datetime.strptime(f"{date} {whole}", "%Y/%m/%d %H:%M:%S").replace(
            microsecond=int((fraction + "000000")[:6]) if fraction else 0)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError):
        return None


class _Segment:
    """One segment's channels: names, units, values, clock and X columns."""

    def __init__(self, lvm: Mapping[str, Any], k: int, x_columns: str, decimal: str) -> None:
        seg = lvm[k]
        self.index = k + 1
        self.start = _start(seg, decimal)
        names = list(seg.get("Channel names") or [])
        data = np.asarray(seg.get("data"), dtype=np.float64)
        if data.ndim != 2:
            data = data.reshape(len(data), -1) if data.size else np.empty((0, len(names)))
        self.comments = [c for c in seg.get("comments", []) if c.strip()]
        names = names[: data.shape[1]]
        self.rows = data.shape[0]
        units = list(seg.get("Y_Unit_Label") or [])
        samples = list(seg.get("Samples") or [])
        x0 = list(seg.get("X0") or [])
        dx = list(seg.get("Delta_X") or [])
        multi = x_columns == "Multi"
        self.x: list[np.ndarray] = []
        self.channels: dict[str, np.ndarray] = {}
        self.units: dict[str, str] = {}
        self.empty: list[str] = []
        self.clocks: list[tuple[float | None, float | None]] = []
        channel = 0
        for j, name in enumerate(names):
            if name == _X:
                self.x.append(data[:, j])
                continue
            if name == _COMMENT:
                continue
            # In the header rows, a channel's fields stand at its own column (Multi: at its X
            # column's, every other field); without X columns, at its position among the channels.
            at = 2 * channel if multi else channel
            channel += 1
            n = _float(samples[at]) if at < len(samples) else None
            if n == 0 and not np.isfinite(data[:, j]).any():
                self.empty.append(name)
                continue
            self.channels[name] = data[:, j]
            self.units[name] = str(units[at]).strip() if at < len(units) else ""
            self.clocks.append((_float(x0[at]) if at < len(x0) else None, _float(dx[at]) if at < len(dx) else None))

    def clock(self) -> tuple[float, float] | None:
        """(X0, Delta_X) shared by the channels, or None when they have none; a refusal when they differ."""
        known = {c for c in self.clocks if c[1]}
        if not known:
            return None
        if len({dx for _, dx in known}) > 1 or len({x0 for x0, _ in known}) > 1:
            raise IngestError("Several time axes", f"the channels of LVM segment {self.index} have different X0/Delta_X "
                              f"({sorted(known)}); one dataset has one time axis")
        x0, dx = next(iter(known))
        return x0 or 0.0, dx


def read_lvm(path: pathlib.Path, *, kind: KindSpec, meta: Mapping[str, Any], settings: ImportSettings = ImportSettings(),
             limits: IngestLimits = DEFAULT_LIMITS) -> RawTable:
    """Read a LabVIEW Measurement file; see the module docstring."""
    import lvm_read

    data = path.read_bytes()
    encoding, bom = choose_encoding(data[: limits.max_header_bytes], settings)
    text = decode_head(data, encoding, bom, True)
    try:
        lvm = lvm_read.read_str(text)
    except (ValueError, SyntaxError, KeyError, IndexError, TypeError) as exc:  # lvm_read's literal_eval and splits on bad headers
        raise IngestError("Corrupt LVM", f"lvm_read could not read the file: {type(exc).__name__}: {exc}") from None
    decimal = str(lvm.get("Decimal_Separator", ".") or ".")
    x_columns = str(lvm.get("X_Columns", "One") or "One")
    segments = [_Segment(lvm, k, x_columns, decimal) for k in range(int(lvm.get("Segments", 0)))]
    segments = [s for s in segments if s.rows]
    if not segments:
        raise IngestError("No data", "the LVM file holds no data rows")
    first = segments[0]
    for s in segments[1:]:
        if list(s.channels) != list(first.channels):
            raise IngestError("Mismatched LVM segments", f"segment {s.index} holds the channels {', '.join(s.channels)}, "
                              f"segment 1 {', '.join(first.channels)}; one dataset holds one set of channels")
    limits.check_channels(len(first.channels), what="the LVM file")
    columns = {name: np.concatenate([s.channels[name] for s in segments]) for name in first.channels}
    units = dict(first.units)
    warnings = [f"LVM channel {name!r} holds no samples; left out" for name in first.empty]
    time_step = time_start = None
    time = _time_of(segments, decimal, warnings)
    if time is not None:
        columns = {"time": time, **columns}
        units = {"time": "s", **units}
    elif first.clock() is not None:
        time_start, time_step = first.clock()
    comments = [c for s in segments for c in s.comments]
    file_meta = {"lvm": jsonable({**{k: lvm[k] for k in _FILE_KEYS if k in lvm}, "segments": len(segments),
                                  "comments": comments[:100], "rows_with_comments": len(comments)})}
    if comments:
        warnings.append(f"{len(comments)} row(s) carry a comment (kept in meta.lvm.comments, not as a channel)")
    return RawTable("lvm", columns, units, file_meta, warnings, settings=settings, time_step=time_step, time_start=time_start)


def _time_of(segments: list[_Segment], decimal: str, warnings: list[str]) -> np.ndarray | None:
    """The time channel: the file's X column(s), or each segment's clock from its start time;
    None for one segment without X columns (the layout step builds it from the clock)."""
    if all(s.x for s in segments):
        for s in segments:
            for j, x in enumerate(s.x[1:], start=2):
                if not np.array_equal(x, s.x[0], equal_nan=True):
                    raise IngestError("Several time axes", f"X_Value column {j} of LVM segment {s.index} differs from its first: "
                                      "the channels are sampled at different times, and one dataset has one time axis")
        return np.concatenate([s.x[0] for s in segments])
    if len(segments) == 1:
        return None
    times, origin, end = [], segments[0].start, 0.0
    for s in segments:
        clock = s.clock()
        if clock is None:
            raise IngestError("No time axis", f"LVM segment {s.index} has neither X_Value columns nor X0/Delta_X")
        x0, dx = clock
        # each write at its own start time; without start times, each segment after the last
        offset = (s.start - origin).total_seconds() if s.start is not None and origin is not None else end
        times.append(offset + x0 + dx * np.arange(s.rows, dtype=np.float64))
        end = float(times[-1][-1]) + dx
    warnings.append(f"the file's {len(segments)} segments are one record, each from its own start time (its Date and Time "
                    "plus X0)")
    return np.concatenate(times)
