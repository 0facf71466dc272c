"""The units a page shows beside the SI units a result keeps, each with its factor in one place.

Results are SI (m, rad, fractions). A view shows centre-of-gravity coordinates in mm, tracking
and synchronous errors in µm, pitch in degrees and errors in % where the paper prints them so:
``MM(0.15)`` is 150.0 and ``MM.unit`` is ``"mm"``, so a column's values and its header cannot
disagree. :func:`decibels` is the FRF magnitude every view draws.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddfs.jobs.units import DEG, MM, PERCENT, UM, Scale

__all__ = ["DEG", "MM", "PERCENT", "Scale", "UM", "decibels", "phase_deg"]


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
