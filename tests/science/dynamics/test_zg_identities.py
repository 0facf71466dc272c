"""Two exact identities of eq. 14-15 (issue 15), for random rigs.

Z_g enters K only through y' = y + Z_g theta_gx (a substitution of determinant 1 that leaves
M and the rigid-body vector alone), so the product of the four non-zero omega^2 does not
depend on Z_g; and trace(M^-1 K) rises by Z_g^2 (k_e1 + k_e2) / J_gx, so the sum of omega^2
rises by exactly that.
"""

import numpy as np

from ddfs.science.dynamics import modes
from ddfs.science.rig import RigParameters
from tests.tolerances import ZG_IDENTITY_RTOL


def _random_rig(rng: np.random.Generator) -> RigParameters:
    log = lambda lo, hi: float(10 ** rng.uniform(np.log10(lo), np.log10(hi)))  # noqa: E731
    L = rng.uniform(0.4, 1.5)
    return RigParameters.from_dict({
        "m_y1": log(2, 50), "m_y2": log(2, 50), "m_s": log(100, 2000), "J_gz": log(5, 200), "J_gx": log(5, 200),
        "drive_inertia": "reflected_mass", "m_r1": log(1, 500), "m_r2": log(1, 500),
        "k_e1": log(1e6, 1e9), "k_e2": log(1e6, 1e9), "k_bx": log(1e6, 1e9), "k_bz": log(1e6, 1e9),
        "L": L, "a": rng.uniform(0.2, 0.8), "X_g": rng.uniform(-0.4, 0.4) * L,
    })


def _omega2(rig, Z_g):
    f = modes(rig, Z_g=Z_g).frequencies_hz
    assert f[0] == 0.0
    return (2 * np.pi * f[1:]) ** 2


def _cases(seed: int, n_rigs: int = 50, n_heights: int = 3):
    """(rig, Z_g, non-zero omega^2 at Z_g = 0, at Z_g) for random rigs and heights (m)."""
    rng = np.random.default_rng(seed)
    for _ in range(n_rigs):
        rig = _random_rig(rng)
        at_zero = _omega2(rig, 0.0)
        for Z in rng.uniform(-0.5, 0.5, size=n_heights):
            yield rig, Z, at_zero, _omega2(rig, Z)


def test_product_of_nonzero_frequencies_does_not_depend_on_z_g():
    worst = max(abs(np.prod(w2) / np.prod(w0) - 1.0) for _, _, w0, w2 in _cases(15))
    assert worst < ZG_IDENTITY_RTOL


def test_sum_of_omega_squared_rises_by_z_g_squared_screw_stiffness_over_pitch_inertia():
    worst = max(abs(np.sum(w2) - np.sum(w0) - Z**2 * (rig.k_e1 + rig.k_e2) / rig.J_gx) / np.sum(w2)
                for rig, Z, w0, w2 in _cases(16))
    assert worst < ZG_IDENTITY_RTOL
