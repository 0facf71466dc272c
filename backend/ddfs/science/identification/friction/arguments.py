"""Argument checks shared by the friction pipeline (and by mass identification): finite 1-D
vectors of one length, increasing time, odd windows, a robust spread."""

from __future__ import annotations

from typing import Any

import numpy as np

from ddfs.science.errors import InvalidInput


def vector(name: str, values: Any) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 1:
        raise InvalidInput(f"{name} must be 1-D, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        bad = int(np.count_nonzero(~np.isfinite(array)))
        raise InvalidInput(f"{name} contains {bad} NaN or infinite values")
    return array


def vectors(**named: Any) -> dict[str, np.ndarray]:
    arrays = {name: vector(name, values) for name, values in named.items()}
    lengths = {name: a.shape[0] for name, a in arrays.items()}
    if len(set(lengths.values())) > 1:
        raise InvalidInput(f"arrays must have the same length, got {lengths}")
    return arrays


def check_time(time: np.ndarray) -> None:
    if time.shape[0] >= 2 and not np.all(np.diff(time) > 0.0):
        raise InvalidInput("time must be strictly increasing")


def odd_window(name: str, window: int, n: int) -> int:
    window = int(window)
    if window < 3 or window % 2 == 0:
        raise InvalidInput(f"{name} must be an odd integer >= 3, got {window!r}")
    if window > n:
        raise InvalidInput(f"{name}={window} is longer than the record ({n} samples)")
    return window


def robust_sigma(values: np.ndarray) -> float:
    if values.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(values - np.median(values))))
