"""The result of importing one file."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ddfs.science.measurement import Measurement


@dataclass(frozen=True)
class ParsedDataset:
    """One imported file.

    Attributes
    ----------
    format : str
        ``"csv"``, ``"tdms"``, ``"uff58"``, ``"uff58b"``, ``"mat5"``, ``"mat73"`` or ``"frf_text"``.
    measurement : Measurement
        Channels renamed to the kind's standard names (``meta["columns"]`` applied), in SI.
    meta : dict
        The caller's metadata merged with what the file said (JSON-serialisable). Keys the
        importer adds: ``kind``, ``source_format``, ``column_map`` (file name -> channel
        name, where renamed), ``original_units`` (channel -> unit in the file, where
        converted), ``sample_interval`` (s, uniform time records) and format sections
        (``csv``, ``tdms``, ``uff``, ``mat``, ``frf_text``).
    warnings : list of str
        Things accepted but worth telling the user (non-uniform sampling, unknown units on
        extra channels, a repaired UFF header, ...).
    """

    format: str
    measurement: Measurement
    meta: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Summary without the arrays: format, channels (name, unit, length), sample rate, meta, warnings."""
        m = self.measurement
        return {
            "format": self.format,
            "channels": [{"name": c.name, "unit": c.unit, "length": c.length} for c in m.channels],
            "sample_rate": m.sample_rate,
            "meta": self.meta,
            "warnings": list(self.warnings),
        }
