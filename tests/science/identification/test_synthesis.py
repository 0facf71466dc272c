"""Synthesis closed forms: modal FRFs vs direct solve, impulse and pulse responses vs numerics."""

import numpy as np
import pytest
import scipy.signal

from ddfs.science.synthesis import (
    SynthesisError,
    half_sine_response,
    impulse_response,
    modal_model_from_mk,
    synthesize_frf,
    synthesize_hammer_record,
)
from tests.tolerances import (ROUND_OFF_RTOL, SYNTHESIS_EXACT_RTOL, SYNTHESIS_MASS_LINE_RTOL, SYNTHESIS_NOISE_LEVEL_RTOL,
                              SYNTHESIS_NUMERIC_RTOL)


def _chain(free: bool = False):
    """5 masses in a spring chain; grounded at the first mass unless ``free`` (then one rigid-body mode)."""
    m = np.array([2.0, 1.5, 1.0, 1.2, 0.8])
    k = [4e5, 3e5, 3.2e5, 2e5, 2.5e5]
    K = np.zeros((5, 5))
    for i, kk in enumerate(k):
        if i == 0:
            if not free:
                K[0, 0] += kk
            continue
        K[i - 1 : i + 1, i - 1 : i + 1] += kk * np.array([[1, -1], [-1, 1]])
    return np.diag(m), K


def test_modal_frf_equals_direct_solve_with_proportional_damping():
    M, K = _chain()
    zeta = 0.02
    model = modal_model_from_mk(M, K, zeta)
    f = np.linspace(1, 200, 50)
    H = synthesize_frf(model, f, kind="receptance")
    # Stiffness-proportional damping gives equal zeta only at one mode; build C from the modes instead.
    phi, w = model.mode_shapes, 2 * np.pi * model.natural_frequencies_hz
    C = M @ phi @ np.diag(2 * zeta * w) @ phi.T @ M
    for n, fk in enumerate(f):
        omega = 2 * np.pi * fk
        direct = np.linalg.inv(K - omega**2 * M + 1j * omega * C)
        np.testing.assert_allclose(H[:, :, n], direct, rtol=SYNTHESIS_EXACT_RTOL, atol=SYNTHESIS_EXACT_RTOL * np.abs(direct).max())
    acc = synthesize_frf(model, f, kind="accelerance", outputs=[1, 2], inputs=[0])
    np.testing.assert_allclose(acc, -(2 * np.pi * f) ** 2 * H[[1, 2]][:, [0]], rtol=SYNTHESIS_EXACT_RTOL)


def test_rigid_body_mode_detected_and_accelerance_finite():
    M, K = _chain(free=True)
    model = modal_model_from_mk(M, K, 0.01)
    assert model.natural_frequencies_hz[0] == 0
    acc = synthesize_frf(model, np.array([0.0, 10.0]), kind="accelerance")
    assert np.all(np.isfinite(acc))
    # Far below the first elastic mode a free body responds as its total mass: a = F / m_total.
    low = synthesize_frf(model, np.array([0.01]), kind="accelerance", outputs=[0], inputs=[0])
    assert low[0, 0, 0].real == pytest.approx(1 / np.trace(M), rel=SYNTHESIS_MASS_LINE_RTOL)


@pytest.mark.parametrize("free", [False, True])
def test_half_sine_response_matches_numerical_convolution(free):
    M, K = _chain(free)
    model = modal_model_from_mk(M, K, 0.03)
    fs_fine = 200_000.0
    t = np.arange(int(0.2 * fs_fine)) / fs_fine
    start, T, a = 0.01, 2e-3, 50.0
    exact = half_sine_response(model, t, start_s=start, duration_s=T, amplitude_n=a, input_dof=1, kind="displacement")
    force = np.where((t >= start) & (t <= start + T), a * np.sin(np.pi * (t - start) / T), 0.0)
    h = impulse_response(model, t, inputs=1)[:, 0, :]
    numeric = np.array([scipy.signal.fftconvolve(h[o], force)[: t.shape[0]] / fs_fine for o in range(5)])
    np.testing.assert_allclose(exact, numeric, atol=SYNTHESIS_NUMERIC_RTOL * np.abs(exact).max())
    # acceleration = second derivative of displacement (checked by finite differences)
    acc = half_sine_response(model, t, start_s=start, duration_s=T, amplitude_n=a, input_dof=1, kind="acceleration")
    fd = np.gradient(np.gradient(exact, t, axis=-1), t, axis=-1)
    # Finite differences are not valid on the kinks of the force at the pulse start and end.
    smooth = np.ones(t.shape[0], dtype=bool)
    for edge in (start, start + T):
        smooth[np.abs(t - edge) < 3 / fs_fine] = False
    smooth[:2] = smooth[-2:] = False
    np.testing.assert_allclose(acc[:, smooth], fd[:, smooth], atol=SYNTHESIS_NUMERIC_RTOL * np.abs(acc).max())


def test_hammer_record_hits_noise_and_clipping():
    M, K = _chain()
    model = modal_model_from_mk(M, K, 0.02)
    rng = np.random.default_rng(5)
    rec = synthesize_hammer_record(
        model, sample_rate_hz=2048, duration_s=5.0, input_dof=0, output_dofs=[0, 4], rng=rng,
        n_hits=2, first_hit_s=0.1, noise_percent=0.0, double_hit=(1, 0.004, 0.5), clip_levels={"acc4": 1.0},
    )
    assert rec.hit_times_s.tolist() == pytest.approx([0.1, 2.55, 2.554], rel=ROUND_OFF_RTOL)
    assert rec.hit_amplitudes_n[2] == pytest.approx(0.5 * rec.hit_amplitudes_n[1], rel=ROUND_OFF_RTOL)
    assert np.abs(rec.responses[1]).max() == pytest.approx(1.0, rel=ROUND_OFF_RTOL)
    m = rec.to_measurement()
    assert m.sample_rate == 2048 and m.names == ["time", "force", "acc0", "acc4"]
    noisy = synthesize_hammer_record(
        model, sample_rate_hz=2048, duration_s=5.0, input_dof=0, output_dofs=[0], rng=np.random.default_rng(5),
        n_hits=2, first_hit_s=0.1, noise_percent=1.0,
    )
    clean = synthesize_hammer_record(
        model, sample_rate_hz=2048, duration_s=5.0, input_dof=0, output_dofs=[0], rng=np.random.default_rng(5),
        n_hits=2, first_hit_s=0.1, noise_percent=0.0,
    )
    ratio = np.std(noisy.responses[0] - clean.responses[0]) / np.sqrt(np.mean(clean.responses[0] ** 2))
    assert ratio == pytest.approx(0.01, rel=SYNTHESIS_NOISE_LEVEL_RTOL)


def test_bad_arguments():
    M, K = _chain()
    with pytest.raises(SynthesisError, match="symmetric"):
        modal_model_from_mk(M, K + np.triu(np.ones((5, 5)), 1), 0.02)
    model = modal_model_from_mk(M, K, 0.02)
    with pytest.raises(SynthesisError, match="outside"):
        synthesize_frf(model, np.array([1.0]), outputs=[7])
    with pytest.raises(SynthesisError, match="damping"):
        modal_model_from_mk(M, K, 1.5)
