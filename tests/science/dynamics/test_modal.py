import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from ddfs.science.dynamics import mac, modes, system_matrices
from tests.science.dynamics.rigs import rig
from tests.tolerances import DYN_FREQ_RTOL, DYN_MATRIX_RTOL, DYN_RIGID_HZ_RTOL, DYN_SHAPE_ATOL, ROUND_OFF_RTOL

TWO_PI = 2 * np.pi


def test_symmetric_rig_matches_closed_forms():
    """X_g = Z_g = 0, equal nuts and screws: the model splits into closed-form pieces."""
    m, k, ms, J, Jx, L, a, kbx, kbz = 7.5, 3e7, 510.0, 78.0, 51.0, 0.8, 0.45, 3e8, 2e8
    p = rig(m_y1=m, m_y2=m, m_s=ms, k_e1=k, k_e2=k, J_gz=J, J_gx=Jx, k_bx=kbx, k_bz=kbz)
    f = modes(p).frequencies_hz
    # nuts in phase against the stage: a 2-mass system, 2m and m_s on a spring 2k
    f_axial = np.sqrt(2 * k * (1 / (2 * m) + 1 / ms)) / TWO_PI
    # nuts in antiphase with yaw: M = diag(2m, J), K = [[2k, -kL], [-kL, kL^2/2 + a^2 k_bx]]
    f_tors = np.sqrt(scipy.linalg.eigvalsh(np.array([[2 * k, -k * L], [-k * L, k * L**2 / 2 + a**2 * kbx]]),
                                           np.diag([2 * m, J]))) / TWO_PI
    f_pitch = np.sqrt(a**2 * kbz / Jx) / TWO_PI
    expected = np.sort(np.r_[0.0, f_axial, f_tors, f_pitch])
    np.testing.assert_allclose(f[1:], expected[1:], rtol=DYN_FREQ_RTOL)
    assert f[0] == 0.0


def test_rigid_body_mode_is_zero_hz_translation():
    res = modes(rig(X_g=0.2, Z_g=0.25))
    assert res.frequencies_hz[0] <= DYN_RIGID_HZ_RTOL * res.frequencies_hz[-1]
    shape = res.shapes[:, 0] / res.shapes[0, 0]
    np.testing.assert_allclose(shape, [1, 1, 1, 0, 0], atol=DYN_SHAPE_ATOL)
    assert res.modes[0].name == "axial"


@pytest.mark.parametrize("X_g,Z_g", [(0.0, 0.0), (0.25, 0.3), (-0.4, 0.1)])
def test_shapes_are_mass_orthonormal_and_solve_the_eigenproblem(X_g, Z_g):
    p = rig(X_g=X_g, Z_g=Z_g)
    M, K = system_matrices(p)
    res = modes(p)
    phi = res.shapes
    np.testing.assert_allclose(phi.T @ M @ phi, np.eye(5), atol=DYN_MATRIX_RTOL * 10)
    w2 = (TWO_PI * res.frequencies_hz) ** 2
    lhs, rhs = K @ phi, M @ phi * w2
    np.testing.assert_allclose(lhs, rhs, atol=DYN_MATRIX_RTOL * np.abs(K).max() * np.abs(phi).max() * 10)


def test_frequencies_agree_with_scipy_generalised_eigh():
    p = rig(X_g=0.15, Z_g=0.2)
    M, K = system_matrices(p)
    ref = np.sqrt(np.clip(scipy.linalg.eigh(K, M, eigvals_only=True), 0, None)) / TWO_PI
    np.testing.assert_allclose(modes(p).frequencies_hz[1:], ref[1:], rtol=DYN_FREQ_RTOL)


@settings(max_examples=25, deadline=None)
@given(scale=st.floats(min_value=1e-2, max_value=1e2), X_g=st.floats(-0.4, 0.4), Z_g=st.floats(0.0, 0.3))
def test_frequencies_scale_with_sqrt_of_stiffness(scale, X_g, Z_g):
    p = rig(X_g=X_g, Z_g=Z_g)
    q = p.with_changes(k_e1=p.k_e1 * scale, k_e2=p.k_e2 * scale, k_bx=p.k_bx * scale, k_bz=p.k_bz * scale)
    np.testing.assert_allclose(modes(q).frequencies_hz[1:], np.sqrt(scale) * modes(p).frequencies_hz[1:],
                               rtol=DYN_FREQ_RTOL)


@pytest.mark.parametrize("X_g", [0.0, 0.3])
def test_pitch_decouples_without_height(X_g):
    p = rig(X_g=X_g, Z_g=0.0)
    res = modes(p)
    pitch = [m for m in res.modes if m.energy_share["theta_gx"] > 0.5]
    assert len(pitch) == 1
    assert pitch[0].frequency_hz == pytest.approx(np.sqrt(p.a**2 * p.k_bz / p.J_gx) / TWO_PI, rel=DYN_FREQ_RTOL)
    assert pitch[0].energy_share["theta_gx"] == pytest.approx(1.0, abs=DYN_SHAPE_ATOL)
    assert pitch[0].name == "pitch"


def test_names_follow_physics_not_order():
    # a soft vertical support puts the pitch mode lowest, a stiff one highest
    low = modes(rig(k_bz=1e6, Z_g=0.1))
    high = modes(rig(k_bz=1e10, Z_g=0.1))
    assert low.modes[1].name.startswith("pitch")
    assert high.modes[-1].name.startswith("pitch")
    assert low.modes[1].energy_share["theta_gx"] > 0.5 and high.modes[-1].energy_share["theta_gx"] > 0.5
    # symmetric rig: the yaw mode with the nuts following is the low-order torsion, the nuts
    # twisting against the stage give the high-order torsion, in-phase nuts the axial mode
    sym = modes(rig(k_e1=3e7, k_e2=3e7, m_y1=7.5, m_y2=7.5))
    names = {m.name for m in sym.modes}
    assert {"axial", "low-order torsion", "high-order torsion", "pitch"} <= names
    axial = [m for m in sym.modes if m.name == "axial" and m.frequency_hz > 0]
    assert len(axial) == 1 and np.sign(axial[0].shape["y1"]) == np.sign(axial[0].shape["y2"])
    for m in sym.modes:
        assert sum(m.energy_share.values()) == pytest.approx(1.0, abs=ROUND_OFF_RTOL)


def test_modes_override_centre_of_gravity():
    p = rig()
    np.testing.assert_allclose(modes(p, Z_g=0.2, X_g=0.1).frequencies_hz,
                               modes(p.with_changes(Z_g=0.2, X_g=0.1)).frequencies_hz, rtol=ROUND_OFF_RTOL)
    with pytest.raises(ValueError, match="X_g"):
        modes(p, X_g=0.5)
    with pytest.raises(ValueError, match="model"):
        modes(p, model="seven_dof")


def test_two_dof_closed_form():
    p = rig(k_e1=3e7, k_e2=3e7)
    f = modes(p, model="two_dof").frequencies_hz
    expected = np.sort([np.sqrt(2 * 3e7 / p.total_mass), np.sqrt((3e7 * p.L**2 / 2 + p.a**2 * p.k_bx) / p.J_gz)]) / TWO_PI
    np.testing.assert_allclose(f, expected, rtol=DYN_FREQ_RTOL)


def test_to_dict_is_json():
    import json

    d = modes(rig(Z_g=0.1)).to_dict()
    json.dumps(d)
    assert d["model"] == "paper" and len(d["modes"]) == 5 and set(d["modes"][2]["shape"]) == {
        "y1", "y2", "y", "theta_gz", "theta_gx"}


def test_mac_properties():
    rng = np.random.default_rng(1)
    a = rng.standard_normal((6, 3)) + 1j * rng.standard_normal((6, 3))
    m = mac(a, a * (2 - 3j))
    np.testing.assert_allclose(np.diag(m), 1.0, rtol=DYN_MATRIX_RTOL)
    assert mac(np.array([1.0, 0, 0]), np.array([0.0, 1, 0]))[0, 0] == 0.0
    assert mac(a, rng.standard_normal((6, 5))).shape == (3, 5)
    q, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    np.testing.assert_allclose(mac(q, q), np.eye(4), atol=ROUND_OFF_RTOL)
    with pytest.raises(ValueError, match="points"):
        mac(np.ones(3), np.ones(4))
