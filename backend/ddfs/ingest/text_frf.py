"""Text FRF files: one Python complex literal per line, e.g. ``(-0.0775+2.68e-08j)``.

This is how the beam FRFs in ``data/real/beam-frf/`` are stored (0..1000 Hz at 1 Hz). The
file carries no frequency axis, so the route is documented and explicit: kind ``frf``, a
``.txt`` extension, the ``frequency_step`` setting (Hz, required; or ``meta["frequency_step"]``),
``frequency_start`` (Hz, default 0), ``meta["channel"]`` (FRF name; default: the file name's stem)
and optionally ``meta["unit"]``. Literals are parsed with :class:`complex` (no eval).
"""

from __future__ import annotations

import pathlib
import re
from typing import Any, Mapping

import numpy as np

from .errors import IngestError
from .kinds import KindSpec
from .settings import ImportSettings
from .table import RawTable


def _stem_name(filename: str) -> str:
    stem = pathlib.PurePath(filename).stem
    return re.sub(r"[^A-Za-z0-9_]+", "_", stem).strip("_") or "H"


def read_frf_text(path: pathlib.Path, *, kind: KindSpec, meta: Mapping[str, Any], filename: str,
                  settings: ImportSettings = ImportSettings()) -> RawTable:
    """Read complex literals, one per line, into ``frequency`` + ``<channel>_re/_im``."""
    if kind.name != "frf":
        raise IngestError("Wrong kind for file", f"a text file of complex values is an FRF; upload it with kind 'frf', not {kind.name!r}")
    step = settings.frequency_step if settings.is_given("frequency_step") else None
    if step is None:
        raise IngestError(
            "Missing metadata",
            "a text FRF file has no frequency axis: give the frequency step (Hz, e.g. 1.0; the frequency_step setting, or "
            "meta.frequency_step) and optionally the frequency start (Hz, default 0) and meta.channel (the FRF name)",
        )
    start = settings.frequency_start if settings.is_given("frequency_start") and settings.frequency_start is not None else 0.0
    name = meta.get("channel") or _stem_name(filename)
    warnings: list[str] = []
    if not meta.get("channel"):
        warnings.append(f"meta.channel not given; the FRF is named {name!r} after the file")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise IngestError("Wrong encoding", f"the text FRF file is not UTF-8 (byte offset {exc.start})") from None
    values: list[complex] = []
    for line_no, line in enumerate(text.splitlines(), start=1):
        cell = line.strip()
        if not cell:
            continue
        try:
            values.append(complex(cell.replace(" ", "")))
        except ValueError:
            raise IngestError("Non-numeric cell", f"line {line_no}: {cell[:40]!r} is not a complex number such as (1.5-0.2j)") from None
    if not values:
        raise IngestError("No data", "the text FRF file holds no values")
    z = np.asarray(values, dtype=np.complex128)
    frequency = start + float(step) * np.arange(len(z), dtype=np.float64)
    unit = str(meta.get("unit", ""))
    columns = {"frequency": frequency, f"{name}_re": z.real.copy(), f"{name}_im": z.imag.copy()}
    units = {"frequency": "Hz", f"{name}_re": unit, f"{name}_im": unit}
    file_meta = {"frf_text": {"lines": len(z), "frequency_start": start, "frequency_step": float(step), "channel": name}}
    return RawTable("frf_text", columns, units, file_meta, warnings, lambda i: f"value {i + 1}",
                    settings=settings.with_detected(frequency_start=start), detected=settings.detected(("frequency_start",)))
