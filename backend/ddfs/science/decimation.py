"""Min/max decimation of long records for display.

A browser cannot draw millions of points, but plain striding hides peaks (an impact, a
resonance burst). Min/max decimation keeps, in each of ``max_points // 2`` equal buckets, the
sample with the smallest and the one with the largest value, in the order they occur, so the
envelope of the signal is drawn exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddfs.science.errors import InvalidInput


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
        raise InvalidInput(f"max_points must be at least 4, got {max_points}")
    n = values.shape[0]
    if n <= max_points:
        return np.arange(n, dtype=np.int64)
    n_buckets = (max_points - 2) // 2  # two picks each, plus the first and the last sample
    width, wider = divmod(n, n_buckets)
    # NaNs never win a bucket: +inf for the minimum, -inf for the maximum (an all-NaN bucket
    # keeps its first sample).
    nan = np.isnan(values)
    lows, highs = (np.where(nan, np.inf, values), np.where(nan, -np.inf, values)) if nan.any() else (values, values)
    picks = [np.zeros(1, dtype=np.int64)]
    # Two runs of equal-width buckets (width + 1, then width) let argmin/argmax run as two reductions.
    for offset, count, w in ((0, wider, width + 1), (wider * (width + 1), n_buckets - wider, width)):
        if count == 0:
            continue
        span = slice(offset, offset + count * w)
        base = offset + np.arange(count, dtype=np.int64) * w
        low, high = base + np.argmin(lows[span].reshape(count, w), axis=1), base + np.argmax(highs[span].reshape(count, w), axis=1)
        # each bucket's two picks in the order they occur: the buckets follow one another, so
        # the whole sequence is sorted without a sort
        picks.append(np.column_stack((np.minimum(low, high), np.maximum(low, high))).ravel())
    picks.append(np.array([n - 1], dtype=np.int64))
    index = np.concatenate(picks)
    keep = np.empty(index.shape[0], dtype=bool)
    keep[0] = True
    np.not_equal(index[1:], index[:-1], out=keep[1:])  # a bucket whose minimum is its maximum, the ends
    return index[keep]


# ---------- overview: a min/max pyramid built once, when a channel is stored ----------

#: Samples per bucket of an overview's finest level, and the factor between levels. A level of
#: width w holds six numbers per w samples (0.75 bytes a sample at w = 64, a tenth of the raw
#: float64); a whole-record plot reads one level, never the raw array.
OVERVIEW_BASE_WIDTH = 64
OVERVIEW_LEVEL_FACTOR = 8
#: Records shorter than this decode in well under a millisecond: no overview is built.
OVERVIEW_MIN_SAMPLES = 16_384


@dataclass(frozen=True)
class OverviewLevel:
    """Per bucket of ``width`` samples (the last one may be shorter): the index and value of its
    minimum and maximum (NaNs ignored; an all-NaN bucket gives its first sample and NaN), and
    the values of its first and last sample. Indices are into the whole record."""

    width: int
    min_index: np.ndarray
    min_value: np.ndarray
    max_index: np.ndarray
    max_value: np.ndarray
    first: np.ndarray
    last: np.ndarray

    @property
    def n_buckets(self) -> int:
        return int(self.min_index.shape[0])


@dataclass(frozen=True)
class Overview:
    """Levels from fine to coarse, each :data:`OVERVIEW_LEVEL_FACTOR` times wider, of a record
    of ``n`` samples."""

    n: int
    levels: tuple[OverviewLevel, ...]


def _bucket_extrema(values: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the minimum and maximum of each ``width``-sample bucket (NaNs never win)."""
    n = values.shape[0]
    n_full = n // width
    # Two masked copies only when there is a NaN: a measured record rarely has one, and the
    # copies were half the cost of building an overview.
    nan = np.isnan(values)
    lows, highs = (np.where(nan, np.inf, values), np.where(nan, -np.inf, values)) if nan.any() else (values, values)
    starts = np.arange(-(-n // width), dtype=np.int64) * width
    imin = np.empty(starts.shape[0], dtype=np.int64)
    imax = np.empty(starts.shape[0], dtype=np.int64)
    if n_full:
        imin[:n_full] = starts[:n_full] + np.argmin(lows[: n_full * width].reshape(n_full, width), axis=1)
        imax[:n_full] = starts[:n_full] + np.argmax(highs[: n_full * width].reshape(n_full, width), axis=1)
    if n_full < starts.shape[0]:  # the shorter last bucket
        imin[-1] = starts[-1] + int(np.argmin(lows[starts[-1]:]))
        imax[-1] = starts[-1] + int(np.argmax(highs[starts[-1]:]))
    return imin, imax


def _group_extrema(level: OverviewLevel, a: int, b: int, group: int) -> tuple[np.ndarray, np.ndarray]:
    """Per run of ``group`` consecutive buckets of ``level[a:b]`` (the last run may be shorter):
    the bucket holding the run's minimum and the one holding its maximum (NaNs never win)."""
    runs = -(-(b - a) // group)
    pad = runs * group - (b - a)
    base = a + np.arange(runs, dtype=np.int64) * group

    def pick(values: np.ndarray, fill: float, reduce) -> np.ndarray:
        segment = np.where(np.isnan(values[a:b]), fill, values[a:b])
        return base + reduce(np.concatenate([segment, np.full(pad, fill)]).reshape(runs, group), axis=1)

    return pick(level.min_value, np.inf, np.argmin), pick(level.max_value, -np.inf, np.argmax)


def _coarser(level: OverviewLevel, factor: int) -> OverviewLevel:
    """The level ``factor`` times wider, from ``level`` alone (argmin of the bucket minima)."""
    k = level.n_buckets
    lo, hi = _group_extrema(level, 0, k, factor)
    ends = np.minimum(np.arange(1, -(-k // factor) + 1) * factor, k) - 1
    return OverviewLevel(level.width * factor, level.min_index[lo], level.min_value[lo], level.max_index[hi],
                         level.max_value[hi], level.first[::factor].copy(), level.last[ends])


def build_overview(values: np.ndarray) -> Overview:
    """The min/max pyramid of a record: levels of :data:`OVERVIEW_BASE_WIDTH`,
    x :data:`OVERVIEW_LEVEL_FACTOR`, ... samples per bucket, down to a level of at most
    ``OVERVIEW_LEVEL_FACTOR`` buckets.

    Parameters
    ----------
    values : ndarray, shape (n,)
    """
    values = np.asarray(values, dtype=float)
    n = values.shape[0]
    width = OVERVIEW_BASE_WIDTH
    imin, imax = _bucket_extrema(values, width)
    starts = np.arange(imin.shape[0], dtype=np.int64) * width
    level = OverviewLevel(width, imin, values[imin], imax, values[imax], values[starts],
                          values[np.minimum(starts + width, n) - 1])
    levels = [level]
    while level.n_buckets > OVERVIEW_LEVEL_FACTOR:
        level = _coarser(level, OVERVIEW_LEVEL_FACTOR)
        levels.append(level)
    return Overview(n, tuple(levels))


@dataclass(frozen=True)
class Decimated:
    """Samples kept for display from ``[start, stop)``: their indices (sorted, unique) and values.
    ``bucket_width`` is the samples per display bucket (0 when every sample is kept)."""

    start: int
    stop: int
    index: np.ndarray
    values: np.ndarray
    bucket_width: int


def overview_may_serve(start: int, stop: int, max_points: int) -> bool:
    """Whether an overview of :func:`build_overview` can serve :func:`from_overview` for
    ``[start, stop)``: not when even its finest level (:data:`OVERVIEW_BASE_WIDTH` samples a
    bucket) is too coarse, so that a short range need not read the overview at all."""
    return stop - start > max_points and (stop - start) / OVERVIEW_BASE_WIDTH >= (max_points - 2) // 2


def from_overview(overview: Overview, start: int, stop: int, max_points: int) -> Decimated | None:
    """Min/max decimation of ``[start, stop)`` read from the overview, or None when even its
    finest level is too coarse for ``max_points`` (a fine zoom: decimate the raw samples).

    The display buckets are whole buckets of one level, so the range is widened to that
    level's bucket edges (at most one bucket each side; ``start``/``stop`` of the answer say
    where). Each display bucket keeps its minimum and maximum, and the range its first and last
    sample: the same envelope :func:`minmax_indices` draws from the raw record.
    """
    if max_points < 4:
        raise InvalidInput(f"max_points must be at least 4, got {max_points}")
    n_buckets = (max_points - 2) // 2
    usable = [lv for lv in overview.levels if (stop - start) / lv.width >= n_buckets]
    if stop - start <= max_points or not usable:
        return None
    level = usable[-1]  # the coarsest that still gives every display bucket a whole level bucket
    a, b = start // level.width, min(level.n_buckets, -(-stop // level.width))
    group = -(-(b - a) // n_buckets)
    lo, hi = _group_extrema(level, a, b, group)
    first, stop_at = a * level.width, min(overview.n, b * level.width)
    index = np.concatenate(([first], level.min_index[lo], level.max_index[hi], [stop_at - 1]))
    values = np.concatenate(([level.first[a]], level.min_value[lo], level.max_value[hi], [level.last[b - 1]]))
    index, keep = np.unique(index, return_index=True)
    return Decimated(first, stop_at, index, values[keep], group * level.width)


def decimate(values: np.ndarray, start: int, stop: int, max_points: int) -> Decimated:
    """:func:`minmax_indices` of the raw ``values[start:stop]`` as a :class:`Decimated`."""
    segment = values[start:stop]
    idx = minmax_indices(segment, max_points)
    n_buckets = (max_points - 2) // 2
    width = 0 if idx.shape[0] == segment.shape[0] else -(-segment.shape[0] // n_buckets)
    return Decimated(start, stop, idx + start, segment[idx], width)
