"""Channels a dataset kind implies but does not store, computed from its stored channels when
read (``GET /api/v1/datasets/{id}/data``), on the full record before any decimation.

A synchronous-error run (kind ``sync_error``) stores the two screw positions and their
references; what the engineer looks at is their difference. Each derived channel is computed
sample by sample from channels of the same record, so its min/max decimation keeps its own
envelope (decimating y1 and y2 separately and subtracting would pair different samples).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np


@dataclass(frozen=True)
class DerivedChannel:
    """One channel computed from stored ones.

    Attributes
    ----------
    name : str
    unit : str
        SI unit of the values (the pages may show a scaled unit, e.g. um).
    sources : tuple of str
        The stored channels it is computed from.
    compute : callable
        ``compute(values) -> ndarray`` with ``values`` the source arrays by name, shape (n,).
    description : str
    """

    name: str
    unit: str
    sources: tuple[str, ...]
    compute: Callable[[Mapping[str, np.ndarray]], np.ndarray]
    description: str

    def to_dict(self) -> dict[str, object]:
        return {"name": self.name, "unit": self.unit, "sources": list(self.sources), "description": self.description}


DERIVED: dict[str, tuple[DerivedChannel, ...]] = {
    "sync_error": (
        DerivedChannel("sync_error", "m", ("y1", "y2"), lambda v: v["y2"] - v["y1"],
                       "synchronous error y2 - y1 between the two screw drives"),
        DerivedChannel("tracking_error_y1", "m", ("y1", "y1_ref"), lambda v: v["y1"] - v["y1_ref"],
                       "tracking error of drive 1, y1 - y1_ref"),
        DerivedChannel("tracking_error_y2", "m", ("y2", "y2_ref"), lambda v: v["y2"] - v["y2_ref"],
                       "tracking error of drive 2, y2 - y2_ref"),
    ),
}


def derived_for(kind: str, stored: set[str]) -> dict[str, DerivedChannel]:
    """The derived channels of a dataset of ``kind`` whose sources it stores (and which it does
    not store itself under the same name)."""
    return {d.name: d for d in DERIVED.get(kind, ()) if set(d.sources) <= stored and d.name not in stored}
