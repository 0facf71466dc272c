"""The units shown beside the SI units a result keeps, each with its factor in one place, for
the pages' views (:mod:`ddfs.pages.figures.units` re-exports them) and for a job's or a command's
one-line message alike, so that a value's text and its unit cannot disagree.

Results are SI (m, rad, fractions): ``MM(0.15)`` is 150.0 and ``MM.unit`` is ``"mm"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["DEG", "MM", "PERCENT", "Scale", "UM"]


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
