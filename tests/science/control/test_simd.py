"""The compiled loop's vector building blocks (ddfs.science.control.simd) against numpy."""

import numba
import numpy as np
import pytest

from ddfs.science.control import simd
from tests.tolerances import CONTROL_SIMD_MATVEC_RTOL, CONTROL_SIMD_ULP


def _lanes(fn):
    @numba.njit(error_model="numpy", fastmath={"contract"})
    def apply(x, out):
        for i in range(x.size):
            out[i] = fn(x[i])
    return lambda x: (lambda out: (apply(x, out), out)[1])(np.empty_like(x))


_tanh, _tanh_without_exp, _exp, _exp_neg = (_lanes(f) for f in (simd.tanh, simd.tanh_without_exp, simd.exp, simd.exp_neg))


def _ulp(got, want):
    return float(np.max(np.abs(got - want) / np.spacing(np.abs(want))))


@pytest.mark.parametrize("lo, hi", [(-1e-300, 1e-300), (-1e-8, 1e-8), (-0.7, 0.7), (0.62, 0.63), (-30.0, 30.0)])
def test_tanh_within_two_ulp(lo, hi):
    x = np.random.default_rng(1).uniform(lo, hi, 200_000)
    assert _ulp(_tanh(x), np.tanh(x)) <= CONTROL_SIMD_ULP


def test_tanh_special_values():
    x = np.array([0.0, np.inf, -np.inf, 22.0, -22.0, 1e300, 5e-324])
    np.testing.assert_array_equal(_tanh(x), np.tanh(x))
    assert np.isnan(_tanh(np.array([np.nan]))[0]) and np.isnan(_tanh_without_exp(np.array([np.nan]))[0])


def test_tanh_without_exp_where_it_applies():
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.uniform(-0.625, 0.625, 100_000), rng.uniform(22.0, 1e3, 100), -rng.uniform(22.0, 1e300, 100)])
    needs = _lanes(simd.tanh_needs_exp)
    assert not np.any(needs(x)) and np.all(needs(np.array([0.625, -1.0, 21.9])))
    assert _ulp(_tanh_without_exp(x), np.tanh(x)) <= CONTROL_SIMD_ULP


@pytest.mark.parametrize("lo, hi", [(-708.0, 709.0), (-1.0, 1.0), (-708.0, -700.0), (700.0, 709.0)])
def test_exp_within_two_ulp(lo, hi):
    x = np.random.default_rng(3).uniform(lo, hi, 200_000)
    assert _ulp(_exp(x), np.exp(x)) <= CONTROL_SIMD_ULP


def test_exp_neg_is_zero_below_the_normal_range():
    p = np.random.default_rng(4).uniform(0.0, simd.EXP_NEG_ZERO, 200_000)
    assert _ulp(_exp_neg(p), np.exp(-p)) <= CONTROL_SIMD_ULP
    np.testing.assert_array_equal(_exp_neg(np.array([0.0, 708.5, 1e4, np.inf])), [1.0, 0.0, 0.0, 0.0])


@numba.njit
def _products(M8, M12, M24, v, w):
    out = np.zeros(40)
    simd.matvec(out, 0, M8, v, 0, 8, 12, 3)      # three partial sums
    simd.matvec(out, 8, M24, v, 2, 24, 7, 1)     # 8 + 8 + 8 lanes, offset input
    simd.matvec(w, 0, M12, w, 0, 12, 16, 1)      # in place: reads w[0:16], writes w[0:12]
    return out


def test_matvec_equals_numpy_in_every_form():
    rng = np.random.default_rng(5)
    M8, M12, M24 = rng.standard_normal((12, 8)), rng.standard_normal((16, 12)), rng.standard_normal((7, 24))
    v, w = rng.standard_normal(12), rng.standard_normal(16)
    w_in = w.copy()
    out = _products(M8, M12, M24, v, w)
    for got, want in ((out[:8], M8.T @ v), (out[8:32], M24.T @ v[2:9]), (w[:12], M12.T @ w_in)):
        np.testing.assert_allclose(got, want, rtol=CONTROL_SIMD_MATVEC_RTOL, atol=CONTROL_SIMD_MATVEC_RTOL * np.abs(want).max())
    np.testing.assert_array_equal(out[32:], 0.0)
    np.testing.assert_array_equal(w[12:], w_in[12:])


_gather_scaled = simd.gather((5, 0, 1, 2, 9, 9, 3, 4), scale=10)
_gather_plain = simd.gather((3, 2, 1, 0))


@numba.njit
def _gathers(v, out):
    _gather_scaled(out, 4, v)
    _gather_plain(v, 0, v)  # in place: reads v[0:4] before it writes them


def test_gather_takes_scattered_lanes_in_vectors_of_four():
    v = np.random.default_rng(6).standard_normal(18)
    v_in, out = v.copy(), np.zeros(12)
    _gathers(v, out)
    idx = [5, 0, 1, 2, 9, 9, 3, 4]
    np.testing.assert_array_equal(out[4:], v_in[idx] * v_in[10:18])  # one rounding, as a scalar product
    np.testing.assert_array_equal(out[:4], 0.0)
    np.testing.assert_array_equal(v[:4], v_in[[3, 2, 1, 0]])
    np.testing.assert_array_equal(v[4:], v_in[4:])
    with pytest.raises(ValueError, match="multiple of 4"):
        simd.gather((0, 1, 2))
