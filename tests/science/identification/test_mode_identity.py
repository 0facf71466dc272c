"""Mode identity by physics (issue 25): pitch is the mode with the largest pitch share at every
Z_g, and the Z_g-invariant product chooses which measured frequency is which mode.

Oracles: the modes of the truth rig solved here with scipy.linalg.eigh (kinetic-energy shares
m_j phi_j^2 computed in the test), the truth's own frequencies at the second height, and the
product of the printed frequencies.
"""

import numpy as np
import pytest
import scipy.linalg

from ddfs.science.dynamics import modes, system_matrices
from ddfs.science.identification.mode_identity import study_identities
from ddfs.science.identification.updating import MACHINE_TOOL_BOUNDS
from ddfs.science.rig import RigParameters
from tests.tolerances import IDENTITY_RECOVERY_RTOL

FITTED = ("k_e1", "k_bx", "k_bz", "J_gz")
TIES = {"k_e2": "k_e1"}
BOUNDS = {n: MACHINE_TOOL_BOUNDS[n] for n in FITTED}


def _rig(**changes) -> RigParameters:
    """A stage like the paper's (rotor inertia reflected onto the nut DOFs), equal screws."""
    base = dict(m_y1=7.53, m_y2=7.61, m_s=510.0, J_gz=14.0, J_gx=13.0, k_e1=1.0e8, k_e2=1.0e8, k_bx=7e7, k_bz=2.3e8,
                L=0.8, a=0.45, drive_inertia="reflected_mass", m_r1=263.7, m_r2=260.6)
    base.update(changes)
    return RigParameters.from_dict(base)


def _eigen(rig, Z_g, X_g=0.0):
    """Frequencies (Hz, ascending, rigid mode dropped) and kinetic-energy shares (DOF x mode)."""
    M, K = system_matrices(rig.with_changes(Z_g=Z_g, X_g=X_g))
    w2, phi = scipy.linalg.eigh(K, M)
    share = np.diag(M)[:, None] * phi**2
    share /= share.sum(axis=0)
    return np.sqrt(np.clip(w2[1:], 0, None)) / (2 * np.pi), share[:, 1:]


@pytest.mark.parametrize("X_g,Z_g", [(0.0, 0.0), (0.0, 0.3), (0.3, 0.15), (-0.4, 0.3)])
@pytest.mark.parametrize("k_bz", [3e7, 1.6e8, 2.3e8, 1e9])
def test_pitch_is_the_mode_with_the_largest_pitch_share(X_g, Z_g, k_bz):
    rig = _rig(k_bz=k_bz)
    f, share = _eigen(rig, Z_g, X_g)
    res = modes(rig, Z_g=Z_g, X_g=X_g)
    pitch = res.by_role("pitch")
    assert pitch.frequency_hz == pytest.approx(f[int(np.argmax(share[4]))], rel=IDENTITY_RECOVERY_RTOL)
    assert pitch.name.startswith("pitch")
    # one mode of each identity, whatever the order of frequency
    assert sorted(m.role for m in res.modes) == sorted(["rigid", "axial", "low-order torsion", "high-order torsion", "pitch"])


def _campaign(truth):
    """What a bench would measure: the four elastic frequencies at Z_g = 0 (unnamed, in order), and
    at 300 mm the two modes that move with Z_g, named by the bench (axial, pitch)."""
    f0, _ = _eigen(truth, 0.0)
    f3, share3 = _eigen(truth, 0.3)
    pitch = int(np.argmax(share3[4]))
    stage_y = share3[2].copy()
    stage_y[pitch] = -1.0  # the axial mode: of the others, the one that moves the stage along y most
    axial = int(np.argmax(stage_y))
    return list(f0), {"Z_g": 0.3, "X_g": 0.0, "modes": {"pitch and torsion": f3[pitch], "axial and torsion": f3[axial]}}, f3


@pytest.mark.parametrize("k_bz", [2.3e8, 1.6e8], ids=["pitch highest", "pitch below high-order torsion"])
def test_product_test_identifies_pitch_on_a_synthetic_campaign(k_bz):
    truth = _rig(k_bz=k_bz)
    f0, second, f3 = _campaign(truth)
    start = truth.with_changes(k_e1=1.3e8, k_e2=1.3e8, k_bx=5e7, k_bz=3e8, J_gz=11.0)  # J_gx known (held)
    study = study_identities(start, f0, second=second, parameters=FITTED, ties=TIES, bounds=BOUNDS)
    assert len(study.hypotheses) > 1  # at one height several assignments fit exactly
    for h in study.hypotheses:
        for row in h.fit.after:
            if row["relative_error"] is not None:
                assert row["relative_error"] < IDENTITY_RECOVERY_RTOL
    best = study.best
    _, share0 = _eigen(truth, 0.0)
    assert best.by_role(f0)["pitch"] == pytest.approx(f0[int(np.argmax(share0[4]))], rel=IDENTITY_RECOVERY_RTOL)
    for name in ("k_e1", "k_bx", "k_bz", "J_gz"):
        assert best.fit.updated.to_dict()[name] == pytest.approx(getattr(truth, name), rel=IDENTITY_RECOVERY_RTOL), name
    np.testing.assert_allclose(modes(best.fit.updated, Z_g=0.3).frequencies_hz[1:], f3, rtol=IDENTITY_RECOVERY_RTOL)
    assert study.tests[study.chosen]["product_ratio"] == pytest.approx(1.0, abs=IDENTITY_RECOVERY_RTOL)
    assert study.tests[study.chosen]["implied_J_gx"] == pytest.approx(truth.J_gx, rel=IDENTITY_RECOVERY_RTOL)
    # the hypotheses that put other frequencies on the two moving modes fail the product test
    others = [t["product_ratio"] for i, t in enumerate(study.tests) if set(study.hypotheses[i].by_role(f0)[r]
              for r in ("axial", "pitch")) != {best.by_role(f0)[r] for r in ("axial", "pitch")}]
    assert others and min(abs(np.log(r)) for r in others) > 10 * IDENTITY_RECOVERY_RTOL


def test_without_a_second_height_the_hypothesis_nearest_the_rig_is_taken():
    truth = _rig()
    f0, _, _ = _campaign(truth)
    study = study_identities(truth, f0, parameters=FITTED, ties=TIES, bounds=BOUNDS)
    assert study.tests[study.chosen]["prior_distance"] == pytest.approx(0.0, abs=IDENTITY_RECOVERY_RTOL)
    assert all(t["product_ratio"] is None for t in study.tests) and "no second height" in study.reason
