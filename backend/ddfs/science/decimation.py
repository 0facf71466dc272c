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

    The record is cut into ``(max_points - 2) // 2`` buckets that cover it whole: when the
    length does not divide evenly, the first ``n % n_buckets`` buckets are one sample wider
    (never a short tail bucket, whose two picks would draw its samples as one straight line).
    The first and the last sample are always kept, so the drawn range is the record's.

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
    n_buckets = (max_points - 2) // 2  # two picks each, plus the first and the last sample
    width, wider = divmod(n, n_buckets)
    if np.isnan(values).any():
        # NaNs must not win a bucket: replace them by a value that is neither min nor max.
        values = np.where(np.isnan(values), np.nanmedian(values) if not np.isnan(values).all() else 0.0, values)
    picks = [np.array([0, n - 1], dtype=np.int64)]
    # Two runs of equal-width buckets (width + 1, then width) let argmin/argmax run as two reductions.
    for offset, count, w in ((0, wider, width + 1), (wider * (width + 1), n_buckets - wider, width)):
        if count == 0:
            continue
        body = values[offset: offset + count * w].reshape(count, w)
        base = offset + np.arange(count, dtype=np.int64) * w
        picks += [base + np.argmin(body, axis=1), base + np.argmax(body, axis=1)]
    return np.unique(np.concatenate(picks))
