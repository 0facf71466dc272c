"""Min/max decimation of long records for display.

A browser cannot draw millions of points, but plain striding hides peaks (an impact, a
resonance burst). Min/max decimation keeps, in each of ``max_points // 2`` equal buckets, the
sample with the smallest and the one with the largest value, in the order they occur, so the
envelope of the signal is drawn exactly.
"""

from __future__ import annotations

import numpy as np


def minmax_indices(values: np.ndarray, max_points: int) -> np.ndarray:
    """Indices (sorted, unique) of at most ``max_points`` samples that keep the envelope.

    Parameters
    ----------
    values : ndarray, shape (n,)
        The signal. NaNs are ignored inside a bucket (an all-NaN bucket keeps its first sample).
    max_points : int
        At least 4.

    Returns
    -------
    ndarray of int64
        All indices when ``n <= max_points``.
    """
    if max_points < 4:
        raise ValueError(f"max_points must be at least 4, got {max_points}")
    n = values.shape[0]
    if n <= max_points:
        return np.arange(n, dtype=np.int64)
    # One bucket is kept back for the tail that does not fill a whole bucket, so the result
    # never exceeds max_points; equal-size buckets let argmin/argmax run as one reduction.
    n_buckets = max(1, (max_points - 2) // 2)
    width = n // n_buckets
    body = values[: width * n_buckets].reshape(n_buckets, width)
    if np.isnan(body).any():
        # NaNs must not win a bucket: replace them by a value that is neither min nor max.
        body = np.where(np.isnan(body), np.nanmedian(body) if not np.isnan(body).all() else 0.0, body)
    base = np.arange(n_buckets, dtype=np.int64) * width
    picks = [base + np.argmin(body, axis=1), base + np.argmax(body, axis=1)]
    start = width * n_buckets
    if start < n:
        tail = values[start:]
        if np.isnan(tail).all():
            picks.append(np.array([start], dtype=np.int64))
        else:
            picks.append(start + np.array([np.nanargmin(tail), np.nanargmax(tail)], dtype=np.int64))
    return np.unique(np.concatenate(picks))
