"""Min/max decimation for display: the whole record, its last sample, every bucket's extremes,
for lengths that do not divide into the buckets evenly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddfs.science.decimation import minmax_indices

# (n samples, max_points): none divides evenly; the first is the 1.72 s record at 2 kHz.
UNEVEN = [(3441, 1000), (10_007, 800), (2_400_001, 4000), (4001, 4000), (9, 4), (101, 7)]


@pytest.mark.parametrize("n, max_points", UNEVEN)
def test_the_whole_record_is_covered_and_the_last_sample_kept(n, max_points):
    rng = np.random.default_rng(n)
    values = rng.standard_normal(n)
    idx = minmax_indices(values, max_points)
    assert idx.size <= max_points and np.all(np.diff(idx) > 0)
    assert idx[0] == 0 and idx[-1] == n - 1
    n_buckets = (max_points - 2) // 2
    widest = math.ceil(n / n_buckets)
    # No stretch of the record is left to a straight line: kept samples are at most two buckets apart.
    assert np.diff(idx).max() <= 2 * widest


@pytest.mark.parametrize("n, max_points", UNEVEN)
def test_every_bucket_keeps_its_minimum_and_maximum(n, max_points):
    values = np.random.default_rng(n + 1).standard_normal(n)
    idx = set(minmax_indices(values, max_points).tolist())
    n_buckets = (max_points - 2) // 2
    width, wider = divmod(n, n_buckets)
    edges = np.concatenate(([0], np.cumsum([width + 1] * wider + [width] * (n_buckets - wider))))
    assert edges[-1] == n
    for lo, hi in zip(edges[:-1], edges[1:]):
        assert lo + int(np.argmin(values[lo:hi])) in idx and lo + int(np.argmax(values[lo:hi])) in idx


def test_a_peak_in_the_last_samples_is_kept():
    values = np.zeros(3441)
    values[-3] = 5.0  # an event just before the end, where a short tail bucket used to be
    idx = minmax_indices(values, 1000)
    assert 3438 in idx and idx[-1] == 3440


def test_nans_never_win_a_bucket_and_short_records_are_whole():
    values = np.sin(np.linspace(0, 20, 5003))
    values[100:300] = np.nan
    idx = minmax_indices(values, 500)
    assert int(np.nanargmax(values)) in idx and int(np.nanargmin(values)) in idx
    picked_nan = np.flatnonzero(np.isnan(values[idx]))
    assert np.all((idx[picked_nan] >= 100) & (idx[picked_nan] < 300))  # only where a bucket is all NaN
    np.testing.assert_array_equal(minmax_indices(values[:400], 500), np.arange(400))
    with pytest.raises(ValueError, match="at least 4"):
        minmax_indices(values, 3)


# ---------- the stored overview (a min/max pyramid) ----------

from ddfs.science.decimation import OVERVIEW_BASE_WIDTH, build_overview, decimate, from_overview  # noqa: E402

# (n, start, stop, max_points): whole records of lengths that divide into no level, and zooms
# whose edges fall inside buckets.
OVERVIEW_CASES = [(2_400_001, 0, 2_400_001, 1400), (100_003, 0, 100_003, 1000), (100_003, 17_001, 83_333, 800),
                  (1_000_000, 999_000 - 64 * 700, 999_999, 1400), (65_537, 1, 65_536, 300)]


def _display_edges(d, n):
    """The display buckets of a decimation read from the overview: ``bucket_width`` apart from ``start``."""
    edges = np.arange(d.start, d.stop, d.bucket_width)
    return np.append(edges, min(d.stop, n))


@pytest.mark.parametrize("n, start, stop, max_points", OVERVIEW_CASES)
def test_the_overview_envelope_is_the_raw_envelope_per_bucket(n, start, stop, max_points):
    rng = np.random.default_rng(n + start)
    values = np.cumsum(rng.standard_normal(n))
    values[rng.integers(0, n, 40)] = np.nan  # dropouts never win a bucket
    d = from_overview(build_overview(values), start, stop, max_points)
    assert d is not None and d.index.size <= max_points and np.all(np.diff(d.index) > 0)
    assert d.start <= start and d.stop >= stop and d.start > start - d.bucket_width and d.stop < stop + d.bucket_width
    np.testing.assert_array_equal(d.values, values[d.index])  # the values are the samples' own
    assert d.index[0] == d.start and d.index[-1] == d.stop - 1  # the range to its last sample
    kept = dict(zip(d.index.tolist(), d.values.tolist()))
    edges = _display_edges(d, n)
    for lo, hi in zip(edges[:-1], edges[1:]):
        bucket = values[lo:hi]
        assert lo + int(np.nanargmin(bucket)) in kept and lo + int(np.nanargmax(bucket)) in kept
        inside = [v for i, v in kept.items() if lo <= i < hi]
        assert min(inside) == np.nanmin(bucket) and max(inside) == np.nanmax(bucket)


def test_a_whole_record_from_the_overview_keeps_its_last_sample():
    n = 2_400_001
    values = np.zeros(n)
    values[-2], values[-1] = 7.0, -3.0  # an event in the record's last samples
    d = from_overview(build_overview(values), 0, n, 1400)
    assert d.index[-1] == n - 1 and d.values[-1] == -3.0 and n - 2 in d.index


def test_fine_zooms_and_short_ranges_are_left_to_the_raw_samples():
    overview = build_overview(np.arange(200_000.0))
    assert from_overview(overview, 1000, 1000 + OVERVIEW_BASE_WIDTH * 600, 1400) is None  # finer than a level
    assert from_overview(overview, 0, 1400, 1400) is None  # every sample fits
    raw = decimate(np.arange(200_000.0), 1000, 2000, 1400)
    np.testing.assert_array_equal(raw.index, np.arange(1000, 2000))
    assert raw.bucket_width == 0


def test_overview_may_serve_says_exactly_when_the_overview_serves():
    """A short range skips reading the overview: only where from_overview would decline it."""
    from ddfs.science.decimation import overview_may_serve

    n = 500_000
    overview = build_overview(np.cumsum(np.random.default_rng(3).standard_normal(n)))
    for start, stop, max_points in [(0, 20_000, 2000), (0, 63_935, 2000), (0, 63_936, 2000), (0, 63_999, 2000), (1, 1400, 1400),
                                    (0, 1401, 1400), (1000, 1000 + OVERVIEW_BASE_WIDTH * 600, 1400), (0, n, 1400), (17, 300_017, 4),
                                    (0, 260, 4), (0, 256, 4)]:
        served = from_overview(overview, start, stop, max_points) is not None
        assert overview_may_serve(start, stop, max_points) == served, (start, stop, max_points)
