"""FRF estimators: MIMO recovery, scipy agreement, noise bias of H1/H2, coherence, channel round trip."""

import numpy as np
import pytest
import scipy.signal

from ddfs.science.identification.frf_estimate import (
    FrfEstimate,
    FrfEstimateError,
    estimate_frf,
    estimate_frf_from_measurement,
)
from ddfs.science.measurement import Measurement
from tests.tolerances import (
    COHERENCE_NOISE_FREE_ATOL,
    FRF_BIASED_MIN_RATIO,
    FRF_NOISE_FREE_RTOL,
    FRF_NOISY_RTOL,
    SPECTRA_MATCH_SCIPY_RTOL,
)

FS = 1024.0
NPERSEG = 512
# Lines 0 and 1 excluded from exact comparisons: the per-segment mean removal (detrend="constant")
# empties the DC line, and the Hann window spreads that into line 1.
AC = slice(2, None)
# Short FIR filters: exact discrete-time systems whose true FRF freqz gives.
B = {
    (0, 0): [0.5, 0.3, -0.2, 0.1],
    (0, 1): [0.2, -0.4, 0.1],
    (1, 0): [1.0, 0.5],
    (1, 1): [0.3, 0.3, 0.3, -0.1],
    (2, 0): [-0.6, 0.2, 0.05],
    (2, 1): [0.1, 0.8],
}


def _true_h(frequency_hz, n_out=3, n_in=2):
    return np.array(
        [[scipy.signal.freqz(B[o, i], 1, worN=frequency_hz, fs=FS)[1] for i in range(n_in)] for o in range(n_out)]
    )


def _mimo(n=200_000, seed=1):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((2, n))
    y = np.array([sum(scipy.signal.lfilter(B[o, i], 1, x[i]) for i in range(2)) for o in range(3)])
    return x, y


def test_mimo_two_uncorrelated_inputs_recovers_true_h():
    x, y = _mimo()
    est = estimate_frf(x, y, FS, nperseg=NPERSEG)
    h_true = _true_h(est.frequency_hz)
    assert est.H.shape == (3, 2, NPERSEG // 2 + 1)
    scale = np.abs(h_true).max()
    np.testing.assert_allclose(est.H[..., AC], h_true[..., AC], atol=FRF_NOISE_FREE_RTOL * scale)
    np.testing.assert_allclose(est.multiple_coherence[:, AC], 1.0, atol=COHERENCE_NOISE_FREE_ATOL)


def test_mimo_hv_matches_h1_without_noise():
    x, y = _mimo(n=100_000)
    h1 = estimate_frf(x, y, FS, nperseg=NPERSEG)
    hv = estimate_frf(x, y, FS, nperseg=NPERSEG, estimator="Hv")
    np.testing.assert_allclose(hv.H[..., AC], h1.H[..., AC], atol=FRF_NOISE_FREE_RTOL * np.abs(h1.H).max())


def test_mimo_needs_solve_not_division_for_correlated_inputs():
    """Partially correlated inputs: pairwise division G_xiy / G_xixi is wrong, the solve is right."""
    rng = np.random.default_rng(2)
    n = 100_000
    e = rng.standard_normal((2, n))
    x = np.vstack([e[0], 0.6 * e[0] + 0.8 * e[1]])
    y = np.array([sum(scipy.signal.lfilter(B[o, i], 1, x[i]) for i in range(2)) for o in range(3)])
    est = estimate_frf(x, y, FS, nperseg=NPERSEG)
    h_true = _true_h(est.frequency_hz)
    np.testing.assert_allclose(est.H[..., AC], h_true[..., AC], atol=FRF_NOISE_FREE_RTOL * np.abs(h_true).max())
    _, gxy = scipy.signal.csd(x[0], y[0], FS, nperseg=NPERSEG)
    _, gxx = scipy.signal.welch(x[0], FS, nperseg=NPERSEG)
    assert np.max(np.abs(gxy / gxx - h_true[0, 0])) > 0.1 * np.abs(h_true[0, 0]).max()


def test_siso_matches_scipy_csd_and_welch():
    x, y = _mimo(n=50_000)
    est = estimate_frf(x[0], y, FS, nperseg=NPERSEG, noverlap=128, window="hamming")
    kw = dict(fs=FS, nperseg=NPERSEG, noverlap=128, window="hamming")
    _, gxx = scipy.signal.welch(x[0], **kw)
    for o in range(3):
        _, gxy = scipy.signal.csd(x[0], y[o], **kw)
        _, gyy = scipy.signal.welch(y[o], **kw)
        np.testing.assert_allclose(est.H[o, 0], gxy / gxx, rtol=SPECTRA_MATCH_SCIPY_RTOL)
        np.testing.assert_allclose(est.coherence[o, 0], np.abs(gxy) ** 2 / (gxx * gyy), rtol=SPECTRA_MATCH_SCIPY_RTOL)
        f, coh = scipy.signal.coherence(x[0], y[o], **kw)
        np.testing.assert_allclose(est.multiple_coherence[o], coh, rtol=SPECTRA_MATCH_SCIPY_RTOL)
    h2 = estimate_frf(x[0], y, FS, estimator="H2", **{k: v for k, v in kw.items() if k != "fs"})
    _, gyy0 = scipy.signal.welch(y[0], **kw)
    _, gyx0 = scipy.signal.csd(y[0], x[0], **kw)
    np.testing.assert_allclose(h2.H[0, 0], gyy0 / gyx0, rtol=SPECTRA_MATCH_SCIPY_RTOL)


def _noisy_siso(noise_on, seed=3):
    rng = np.random.default_rng(seed)
    n = 400 * NPERSEG
    u = rng.standard_normal(n)
    y_clean = scipy.signal.lfilter(B[1, 0], 1, u)
    x = u + (0.5 * rng.standard_normal(n) if noise_on == "input" else 0)
    y = y_clean + (0.5 * np.std(y_clean) * rng.standard_normal(n) if noise_on == "output" else 0)
    h1 = estimate_frf(x, y, FS, nperseg=NPERSEG, noverlap=0)
    h2 = estimate_frf(x, y, FS, nperseg=NPERSEG, noverlap=0, estimator="H2")
    hv = estimate_frf(x, y, FS, nperseg=NPERSEG, noverlap=0, estimator="Hv")
    true = scipy.signal.freqz(B[1, 0], 1, worN=h1.frequency_hz, fs=FS)[1]
    band = slice(5, NPERSEG // 2 - 40)  # away from DC and the zero at Nyquist
    return h1, h2, hv, true, band


def _median_ratio(est, true, band):
    return float(np.median(np.abs(est.H[0, 0, band]) / np.abs(true[band])))


def test_h1_unbiased_with_output_noise_h2_biased_high():
    h1, h2, hv, true, band = _noisy_siso("output")
    assert _median_ratio(h1, true, band) == pytest.approx(1.0, abs=FRF_NOISY_RTOL)
    assert _median_ratio(h2, true, band) > 1 + FRF_BIASED_MIN_RATIO
    assert 1 - FRF_NOISY_RTOL < _median_ratio(hv, true, band) < _median_ratio(h2, true, band)
    assert np.median(h1.coherence[0, 0, band]) < 0.9


def test_h2_unbiased_with_input_noise_h1_biased_low():
    h1, h2, hv, true, band = _noisy_siso("input")
    assert _median_ratio(h2, true, band) == pytest.approx(1.0, abs=FRF_NOISY_RTOL)
    assert _median_ratio(h1, true, band) < 1 - FRF_BIASED_MIN_RATIO
    assert _median_ratio(h1, true, band) < _median_ratio(hv, true, band) < 1 + FRF_NOISY_RTOL


def test_coherence_is_one_for_noise_free_linear_system():
    x, _ = _mimo(n=20_000)
    y = scipy.signal.lfilter(B[1, 0], 1, x[0])
    est = estimate_frf(x[0], y, FS, nperseg=NPERSEG)
    np.testing.assert_allclose(est.coherence[0, 0, AC], 1.0, atol=COHERENCE_NOISE_FREE_ATOL)


def test_channels_round_trip_through_measurement():
    x, y = _mimo(n=20_000)
    est = estimate_frf(x, y, FS, nperseg=256, input_names=["motor1", "motor2"], output_names=["acc_a", "acc_b", "acc_c"])
    channels = est.to_channels()
    assert "acc_b__motor2_re" in channels and "acc_b__coh" in channels and "acc_b__motor1__coh" in channels
    back = FrfEstimate.from_channels(est.to_measurement())
    np.testing.assert_array_equal(back.H, est.H)
    np.testing.assert_array_equal(back.coherence, est.coherence)
    np.testing.assert_array_equal(back.multiple_coherence, est.multiple_coherence)
    assert back.input_names == est.input_names and back.output_names == est.output_names
    assert back.estimator == "H1" and back.n_averages == est.n_averages
    d = est.to_dict()
    assert len(d["H_re"]) == 3 and len(d["H_re"][0]) == 2


def test_from_measurement_and_validation():
    x, y = _mimo(n=8192)
    m = Measurement.from_arrays({"f1": x[0], "a1": y[0]}, sample_rate=FS)
    est = estimate_frf_from_measurement(m, inputs=["f1"], outputs=["a1"], nperseg=256)
    assert est.input_names == ("f1",)
    with pytest.raises(FrfEstimateError, match="__"):
        estimate_frf(x[0], y[0], FS, nperseg=256, output_names=["bad__name"])
    with pytest.raises(FrfEstimateError, match="estimator"):
        estimate_frf(x[0], y[0], FS, nperseg=256, estimator="H3")
    with pytest.raises(FrfEstimateError, match="H2 with 2 inputs"):
        estimate_frf(x, y, FS, nperseg=256, estimator="H2")
