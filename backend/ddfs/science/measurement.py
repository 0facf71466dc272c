"""The science core's input type: a set of named, unit-tagged float64 channels.

Every importer (``ddfs.ingest``) produces a :class:`Measurement`; every analysis in
``ddfs.science`` takes one (or plain arrays). Complex data such as FRFs is carried as
two real channels ``<name>_re`` and ``<name>_im`` beside a ``frequency`` channel, so
that storage only ever holds float64 vectors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

import numpy as np

from ddfs.science.errors import InvalidInput


@dataclass(frozen=True)
class Channel:
    """One measured quantity.

    Attributes
    ----------
    name : str
        Channel name as the instrument wrote it (``"time"``, ``"force"``, ``"acc_c1_z"``).
    unit : str
        SI unit symbol (``"s"``, ``"N"``, ``"m/s^2"``); ``""`` when dimensionless or unknown.
    values : numpy.ndarray
        1-D float64 array.
    """

    name: str
    unit: str
    values: np.ndarray

    def __post_init__(self) -> None:
        values = np.asarray(self.values, dtype=np.float64)
        if values.ndim != 1:
            raise InvalidInput(f"channel {self.name!r} must be 1-D, got shape {values.shape}")
        object.__setattr__(self, "values", values)

    @property
    def length(self) -> int:
        return int(self.values.shape[0])


@dataclass(frozen=True)
class Measurement:
    """A table of channels of one record, plus what the file said about it.

    Attributes
    ----------
    channels : tuple of Channel
        In file order. Names are unique.
    sample_rate : float or None
        Samples per second (Hz) for uniformly sampled time records, else None.
    meta : dict
        Metadata read from the file (instrument, DOF labels, ...); JSON-serialisable.
    """

    channels: tuple[Channel, ...]
    sample_rate: float | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "channels", tuple(self.channels))
        names = [c.name for c in self.channels]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise InvalidInput(f"duplicate channel names: {', '.join(dupes)}")

    @classmethod
    def from_arrays(
        cls,
        arrays: Mapping[str, Iterable[float] | np.ndarray],
        units: Mapping[str, str] | None = None,
        sample_rate: float | None = None,
        meta: dict[str, Any] | None = None,
    ) -> "Measurement":
        units = units or {}
        return cls(
            channels=tuple(Channel(n, units.get(n, ""), np.asarray(v, dtype=np.float64)) for n, v in arrays.items()),
            sample_rate=sample_rate,
            meta=dict(meta or {}),
        )

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.channels]

    def __contains__(self, name: object) -> bool:
        return any(c.name == name for c in self.channels)

    def channel(self, name: str) -> Channel:
        for c in self.channels:
            if c.name == name:
                return c
        raise KeyError(f"no channel {name!r}; channels are: {', '.join(self.names)}")

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channel(name).values

    def complex(self, name: str) -> np.ndarray:
        """The complex channel stored as ``<name>_re`` / ``<name>_im``."""
        return self[f"{name}_re"] + 1j * self[f"{name}_im"]

    def complex_names(self) -> list[str]:
        """Names ``<name>`` for which both ``<name>_re`` and ``<name>_im`` exist, in order."""
        names = set(self.names)
        return [n[:-3] for n in self.names if n.endswith("_re") and f"{n[:-3]}_im" in names]
