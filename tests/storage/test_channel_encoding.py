"""A channel's encoding for the store: its finite range and its overview, with and without the
NaNs and infinities a measured record may hold (each has a fast path for the usual record that
holds none, which must give what the masked computation gives)."""

from __future__ import annotations

import numpy as np
import pytest

from ddfs.science.decimation import OVERVIEW_BASE_WIDTH, build_overview
from ddfs.storage import arrays, overviews


def _record(n: int, seed: int = 0) -> np.ndarray:
    return np.cumsum(np.random.default_rng(seed).standard_normal(n))


@pytest.mark.parametrize("spoil", ["none", "nan", "inf", "-inf", "nan and inf"])
def test_the_stored_range_is_the_finite_range(spoil):
    values = _record(50_000)
    if "nan" in spoil:
        values[[3, 40_000]] = np.nan
    if spoil in ("inf", "nan and inf"):
        values[7] = np.inf
    if spoil == "-inf":
        values[9] = -np.inf
    finite = values[np.isfinite(values)]
    enc = arrays.encode_channel(values)
    assert (enc.minimum, enc.maximum) == (finite.min(), finite.max())
    np.testing.assert_array_equal(arrays.decode(enc.payload), values)


def test_a_channel_without_a_finite_value_has_no_range():
    assert arrays.finite_range(np.full(10, np.nan)) == (None, None)
    assert arrays.finite_range(np.array([np.inf, -np.inf])) == (None, None)
    assert arrays.finite_range(np.empty(0)) == (None, None)


def test_an_overview_with_nans_is_the_one_without_them_where_they_do_not_win():
    values = _record(100_000, seed=1)
    clean = build_overview(values)
    spoiled = values.copy()
    # a NaN beside each bucket's true extremes changes nothing: NaNs never win a bucket
    lv = clean.levels[0]
    keep = set(lv.min_index.tolist()) | set(lv.max_index.tolist()) | set(range(0, values.size, OVERVIEW_BASE_WIDTH))
    keep |= {min(i + OVERVIEW_BASE_WIDTH, values.size) - 1 for i in range(0, values.size, OVERVIEW_BASE_WIDTH)}
    holes = np.array(sorted(set(range(5, values.size, 97)) - keep))
    spoiled[holes] = np.nan
    got = build_overview(spoiled)
    for a, b in zip(clean.levels, got.levels):
        np.testing.assert_array_equal(a.min_index, b.min_index)
        np.testing.assert_array_equal(a.max_index, b.max_index)
    # and it survives the store's encoding
    decoded = overviews.decode(overviews.encode(got))
    np.testing.assert_array_equal(decoded.levels[0].min_value, got.levels[0].min_value)
