import numpy as np
import pytest

from ddfs.science.dynamics import stiffness_matrix_eq15, system_matrices
from ddfs.science.dynamics.model import rigid_body_vectors
from tests.science.dynamics.rigs import rig
from tests.tolerances import DYN_MATRIX_RTOL, FEW_ULP_RTOL


@pytest.mark.parametrize("X_g,Z_g", [(0.0, 0.0), (0.1, 0.0), (0.0, 0.25), (-0.3, 0.15), (0.4, 0.3)])
def test_layout_stiffness_equals_eq15_with_symmetric_k45(X_g, Z_g):
    p = rig(k_e1=3e7, k_e2=3e7, X_g=X_g, Z_g=Z_g)
    _, K = system_matrices(p)
    K15 = stiffness_matrix_eq15(p)
    scale = np.abs(K15).max()
    np.testing.assert_allclose(K, K15, rtol=0, atol=DYN_MATRIX_RTOL * scale)
    l1, l2 = p.L / 2 - X_g, p.L / 2 + X_g
    assert K[3, 4] == pytest.approx((l2 - l1) * Z_g * 3e7, abs=DYN_MATRIX_RTOL * scale)
    # guides: four blocks at +-a/2 give exactly a^2 k_bx and a^2 k_bz, as eq. 15 prints
    assert K[3, 3] - (l1**2 + l2**2) * 3e7 == pytest.approx(p.a**2 * p.k_bx, rel=DYN_MATRIX_RTOL)
    assert K[4, 4] - 2 * Z_g**2 * 3e7 == pytest.approx(p.a**2 * p.k_bz, rel=DYN_MATRIX_RTOL)


def test_printed_eq15_is_not_symmetric_and_differs_only_in_k45():
    p = rig(k_e1=3e7, k_e2=3e7, X_g=0.1, Z_g=0.2)
    printed = stiffness_matrix_eq15(p, symmetric=False)
    assert printed[3, 4] == -printed[4, 3] != 0
    diff = printed - stiffness_matrix_eq15(p)
    diff[3, 4] = 0.0
    assert not diff.any()


def test_stiffness_is_symmetric_with_unequal_screws():
    _, K = system_matrices(rig(k_e1=1e7, k_e2=4e7, X_g=-0.2, Z_g=0.3))
    np.testing.assert_allclose(K, K.T, rtol=0, atol=DYN_MATRIX_RTOL * np.abs(K).max())


def test_rigid_translation_stretches_no_spring():
    _, K = system_matrices(rig(X_g=0.3, Z_g=0.2))
    r = rigid_body_vectors("paper")[:, 0]
    assert np.abs(K @ r).max() <= DYN_MATRIX_RTOL * np.abs(K).max()


def test_mass_matrix_is_eq14():
    M, _ = system_matrices(rig(J_gz=None))
    p = rig(J_gz=None)
    np.testing.assert_array_equal(M, np.diag([p.m_y1, p.m_y2, p.m_s, p.J_gz_effective, p.J_gx]))


def test_two_dof_matrices_are_eq34_for_equal_screws():
    p = rig(k_e1=3e7, k_e2=3e7, X_g=0.2, Z_g=0.3)  # the 2-DOF model ignores the offsets
    M, K = system_matrices(p, model="two_dof")
    np.testing.assert_allclose(M, np.diag([p.total_mass, p.J_gz]))
    np.testing.assert_allclose(K, np.diag([2 * 3e7, 3e7 * p.L**2 / 2 + p.a**2 * p.k_bx]), rtol=DYN_MATRIX_RTOL, atol=DYN_MATRIX_RTOL * np.abs(K).max())


def test_batched_matrices_equal_single_ones():
    p = rig()
    Z = np.array([0.0, 0.1, 0.3])
    X = np.array([-0.1, 0.0, 0.2])
    M, K = system_matrices(p, overrides={"Z_g": Z, "X_g": X})
    for i in range(3):
        M1, K1 = system_matrices(p, overrides={"Z_g": Z[i], "X_g": X[i]})
        np.testing.assert_array_equal(M[i], M1)
        np.testing.assert_allclose(K[i], K1, rtol=FEW_ULP_RTOL)
