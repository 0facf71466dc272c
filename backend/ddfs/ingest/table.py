"""What every format reader hands to validation: columns as the file named them.

Readers know their format only; renaming to the standard names, unit conversion to SI and
the per-kind checks are shared (``validate``), so a TDMS file and a CSV file with the same
content give the same dataset.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ddfs.science.jsonable import jsonable  # noqa: F401  (re-exported for the readers)


def _sample_location(index: int) -> str:
    return f"sample {index}"


@dataclass
class RawTable:
    """Columns read from one file, before renaming, unit conversion and checks.

    Attributes
    ----------
    format : str
        Format identifier (``"csv"``, ``"tdms"``, ``"uff58"``, ...).
    columns : dict of str to numpy.ndarray
        File column name -> 1-D values, in file order. Float64, except an ``axis`` column
        read from text, which may be an object array of strings.
    units : dict of str to str
        File column name -> unit as the file spelled it (``""`` when it gave none).
    meta : dict
        What the file said about itself (JSON-serialisable).
    warnings : list of str
        Things the reader noticed and the user should know.
    locate : callable
        Row index -> location phrase for messages ("line 57", "sample 55").
    """

    format: str
    columns: dict[str, np.ndarray]
    units: dict[str, str]
    meta: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    locate: Callable[[int], str] = _sample_location

    @property
    def length(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0


