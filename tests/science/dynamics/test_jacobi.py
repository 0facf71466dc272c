"""The batched Jacobi eigen-solver and the two solver entry points against LAPACK."""

import numpy as np
import pytest

from ddfs.science.dynamics import modes, sweep, system_matrices
from ddfs.science.dynamics.jacobi import jacobi_eigh
from ddfs.science.dynamics.modal import JACOBI_MIN_BATCH, solve_eigen, solve_model
from ddfs.science.dynamics.model import model_inputs, rigid_body_vectors
from tests.science.dynamics.rigs import rig
from tests.tolerances import DYN_FREQ_RTOL, DYN_MATRIX_RTOL, DYN_SHAPE_ATOL


def _batch_last(A):
    return np.ascontiguousarray(np.moveaxis(A, 0, -1))


@pytest.mark.parametrize("n", [2, 4, 5])
def test_jacobi_matches_lapack_on_random_symmetric_matrices(n):
    rng = np.random.default_rng(n)
    G = rng.normal(size=(500, n, n))
    A = G + np.swapaxes(G, 1, 2)
    A[:50] = np.diag(rng.normal(size=n))  # already diagonal: nothing to rotate
    A[50:100] = np.eye(n) * 3.0            # a_pq = 0 and a_pp = a_qq: the 0/0 case of the rotation
    w, V = jacobi_eigh(_batch_last(A))
    ref = np.linalg.eigvalsh(A)
    scale = np.abs(ref).max(axis=1, keepdims=True)
    np.testing.assert_allclose(np.sort(w.T, axis=1), ref, rtol=0, atol=DYN_MATRIX_RTOL * scale.max())
    Vb = np.moveaxis(V, -1, 0)  # (B, mode, row)
    np.testing.assert_allclose(Vb @ np.swapaxes(Vb, 1, 2), np.broadcast_to(np.eye(n), A.shape), atol=DYN_MATRIX_RTOL)
    residual = np.einsum("bij,bmj->bmi", A, Vb) - w.T[:, :, None] * Vb
    assert np.abs(residual).max() <= DYN_MATRIX_RTOL * scale.max()


def test_jacobi_overwrite_a_keeps_the_input_unless_asked():
    rng = np.random.default_rng(0)
    G = rng.normal(size=(4, 4, 300))
    A = G + np.swapaxes(G, 0, 1)
    kept = A.copy()
    jacobi_eigh(A)
    np.testing.assert_array_equal(A, kept)
    jacobi_eigh(A, overwrite_a=True)
    assert not np.array_equal(A, kept)


def test_solve_model_equals_solve_eigen_with_varying_masses():
    # sweeping a mass makes the standard-form basis differ at every point (the per-point path)
    p = rig(X_g=0.15, Z_g=0.2)
    m_s = np.linspace(300.0, 900.0, JACOBI_MIN_BATCH + 44)
    inputs = model_inputs(p, {"m_s": m_s})
    a, _ = solve_model(inputs)
    M, K = system_matrices(p, overrides={"m_s": m_s})
    b = solve_eigen(M, K, rigid_body_vectors("paper"))
    np.testing.assert_allclose(a.frequencies_hz[:, 1:], b.frequencies_hz[:, 1:], rtol=DYN_FREQ_RTOL)
    np.testing.assert_allclose(np.abs(a.shapes), np.abs(b.shapes), atol=DYN_SHAPE_ATOL * np.abs(b.shapes).max())
    for i in (0, 137, len(m_s) - 1):
        ref = modes(p.with_changes(m_s=float(m_s[i])))
        np.testing.assert_allclose(a.frequencies_hz[i, 1:], ref.frequencies_hz[1:], rtol=DYN_FREQ_RTOL)


def test_mass_sweep_is_tracked_and_matches_points():
    p = rig(X_g=0.1, Z_g=0.15)
    m_s = np.linspace(300.0, 900.0, 400)
    res = sweep(p, {"m_s": m_s})
    for i in (0, 200, 399):
        ref = modes(p.with_changes(m_s=float(m_s[i]))).frequencies_hz
        np.testing.assert_allclose(np.sort(res.frequencies_hz[i])[1:], ref[1:], rtol=DYN_FREQ_RTOL)
    assert res.tracking_mac_min.min() > 0.9


def test_sweep_signs_follow_the_convention_at_the_first_point():
    p = rig(X_g=0.1, Z_g=0.15)
    Z = np.linspace(0.0, 0.3, 20)
    X = np.linspace(-0.3, 0.3, 20)
    res = sweep(p, {"Z_g": Z, "X_g": X})
    ref = modes(p, Z_g=Z[0], X_g=X[0])
    np.testing.assert_allclose(res.shapes[0, 0], ref.shapes, atol=DYN_SHAPE_ATOL * np.abs(ref.shapes).max())


@pytest.mark.parametrize("model", ["paper", "two_dof"])
@pytest.mark.parametrize("field,lo,hi", [("k_e1", 1e7, 8e7), ("m_y1", 3.0, 30.0), ("L", 0.5, 1.2), ("a", 0.3, 0.7),
                                         ("k_bx", 1e8, 1e9), ("Z_g", 0.0, 0.3), ("X_g", -0.2, 0.2)])
@pytest.mark.parametrize("num", [7, JACOBI_MIN_BATCH + 13])
def test_any_one_field_sweep_equals_the_point_solutions(model, field, lo, hi, num):
    # L and a enter the inertias through eq. 22 when they are unset: masses then vary per point
    p = rig(J_gz=None, J_gx=None, X_g=0.05, Z_g=0.1)
    values = np.linspace(lo, hi, num)
    res = sweep(p, {field: values}, model=model)
    for i in (0, num // 2, num - 1):
        ref = modes(p.with_changes(**{field: float(values[i])}), model=model)
        got = np.sort(res.frequencies_hz[i])
        elastic = ref.frequencies_hz > 1e-6 * ref.frequencies_hz.max()
        np.testing.assert_allclose(got[elastic], ref.frequencies_hz[elastic], rtol=DYN_FREQ_RTOL)
        for r in range(len(ref.frequencies_hz)):  # shapes equal up to sign, matched by frequency
            k = int(np.argmin(np.abs(res.frequencies_hz[i] - ref.frequencies_hz[r])))
            s, e = res.shapes[i, :, k], ref.shapes[:, r]
            assert min(np.abs(s - e).max(), np.abs(s + e).max()) <= DYN_SHAPE_ATOL * np.abs(e).max()


@pytest.mark.parametrize("model", ["paper", "two_dof"])
def test_an_empty_batch_gives_empty_results(model):
    inputs = model_inputs(rig(), {"Z_g": np.zeros(0)})
    sol, _ = solve_model(inputs, model)
    n = 5 if model == "paper" else 2
    assert sol.omega2.shape == (0, n) and sol.shapes.shape == (0, n, n)
    M, K = system_matrices(rig(), model=model, overrides={"Z_g": np.zeros(0)})
    assert solve_eigen(M, K).omega2.shape == (0, n)
