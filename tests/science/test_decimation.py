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
