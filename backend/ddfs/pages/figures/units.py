"""The units a page shows beside the SI units a result keeps, each with its factor in one place.

Results are SI (m, rad, fractions). A view shows centre-of-gravity coordinates in mm, tracking
and synchronous errors in µm, pitch in degrees and errors in % where the paper prints them so:
``MM(0.15)`` is 150.0 and ``MM.unit`` is ``"mm"``, so a column's values and its header cannot
disagree. :func:`decibels` is the FRF magnitude every view draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["DEG", "MM", "PERCENT", "Scale", "UM", "decibels", "phase_deg"]


@dataclass(frozen=True)
class Scale:
    """A unit shown on a page: ``unit`` and the ``factor`` from the SI unit the result keeps."""

    unit: str
    factor: float

    def __call__(self, values: Any) -> Any:
        """``values`` in this unit: a number, None (stays None), a list or tuple of them (None
        entries stay None), or a NumPy array."""
        if values is None:
            return None
        if isinstance(values, np.ndarray):
            return self.factor * values
        if isinstance(values, (list, tuple)):
            return [None if v is None else self.factor * v for v in values]
        return self.factor * values


MM = Scale("mm", 1e3)
#: Tracking and synchronous errors are micrometres, as Tables 6-7 print them.
UM = Scale("µm", 1e6)
DEG = Scale("deg", 180.0 / math.pi)
#: A fraction (a relative error, a damping ratio) in %.
PERCENT = Scale("%", 100.0)


def decibels(h: Any) -> np.ndarray:
    """``20 log10 |h|`` (dB re 1 of h's own unit); |h| = 0 is NaN, drawn as a gap, not -inf
    (which Plotly cannot scale) nor the -6,000 dB of a floor at the smallest double."""
    magnitude = np.abs(np.asarray(h))
    out = np.full(magnitude.shape, np.nan)
    np.log10(magnitude, out=out, where=magnitude > 0)
    return 20.0 * out


def phase_deg(h: Any) -> np.ndarray:
    """The phase of ``h`` in degrees, in (-180, 180]."""
    return np.degrees(np.angle(np.asarray(h)))
