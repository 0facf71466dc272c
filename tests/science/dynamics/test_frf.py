import numpy as np
import pytest

from ddfs.science.dynamics import frf, modes, system_matrices
from tests.science.dynamics.rigs import rig
from tests.tolerances import DYN_FRF_PEAK_REL_HZ, DYN_FRF_RTOL, ROUND_OFF_RTOL

F = np.linspace(1.0, 600.0, 400)


@pytest.mark.parametrize("a,b", [("y1", "y2"), ("y1", "c3.z"), ("c1.y", "c4.x"), ("y2", "theta_gx")])
def test_reciprocity(a, b):
    p = rig(X_g=0.1, Z_g=0.2)
    np.testing.assert_allclose(frf(p, input=a, output=b, frequency_hz=F), frf(p, input=b, output=a, frequency_hz=F),
                               rtol=DYN_FRF_RTOL)


def test_static_receptance_of_the_grounded_two_dof_model():
    p = rig(k_e1=2e7, k_e2=4e7)
    _, K = system_matrices(p, model="two_dof")
    H0 = frf(p, input="y", output="theta_gz", frequency_hz=[0.0], model="two_dof")
    assert H0[0] == pytest.approx(np.linalg.inv(K)[1, 0], rel=DYN_FRF_RTOL)


def test_accelerance_at_zero_hz_is_the_rigid_mass_line():
    p = rig(Z_g=0.1)
    A0 = frf(p, input="y1", output="y", frequency_hz=[0.0], quantity="accelerance")
    assert A0[0] == pytest.approx(1.0 / p.total_mass, rel=DYN_FRF_RTOL)
    with pytest.raises(ValueError, match="unbounded"):
        frf(p, input="y1", output="y", frequency_hz=[0.0])


def test_rayleigh_modal_sum_equals_direct_solution():
    p = rig(X_g=0.2, Z_g=0.1, damping={"model": "rayleigh", "alpha": 2.0, "beta": 2e-5})
    M, K = system_matrices(p)
    C = 2.0 * M + 2e-5 * K
    w = 2 * np.pi * F
    direct = np.array([np.linalg.solve(K - wi**2 * M + 1j * wi * C, np.eye(5)[0])[3] for wi in w])
    np.testing.assert_allclose(frf(p, input="y1", output="theta_gz", frequency_hz=F), direct, rtol=DYN_FRF_RTOL)


def test_peak_at_natural_frequency_and_quantities():
    p = rig(damping={"model": "modal", "ratios": [0.005]})
    res = modes(p)
    for mode in res.modes[1:]:
        # drive and observe the DOF carrying most of the mode's kinetic energy
        dof = max(mode.energy_share, key=mode.energy_share.get)
        fn = mode.frequency_hz
        f = np.arange(fn * 0.97, fn * 1.03, 0.01)
        H = frf(p, input=dof, output=dof, frequency_hz=f)
        assert abs(f[np.argmax(np.abs(H))] - fn) / fn < DYN_FRF_PEAK_REL_HZ
    fn = res.frequencies_hz[2]
    f = np.arange(fn * 0.9, fn * 1.1, 0.01)
    H = frf(p, input="y1", output="y1", frequency_hz=f)
    w = 2 * np.pi * f
    np.testing.assert_allclose(frf(p, input="y1", output="y1", frequency_hz=f, quantity="mobility"), 1j * w * H, rtol=ROUND_OFF_RTOL)
    np.testing.assert_allclose(frf(p, input="y1", output="y1", frequency_hz=f, quantity="accelerance"), -(w**2) * H,
                               rtol=ROUND_OFF_RTOL)


def test_frf_argument_errors():
    p = rig()
    with pytest.raises(ValueError, match="quantity"):
        frf(p, input="y1", output="y2", frequency_hz=F, quantity="compliance")
    with pytest.raises(ValueError, match="frequency_hz"):
        frf(p, input="y1", output="y2", frequency_hz=[-1.0])
    with pytest.raises(ValueError, match="location"):
        frf(p, input="nut3", output="y2", frequency_hz=F)
