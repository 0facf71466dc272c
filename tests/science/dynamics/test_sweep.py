import numpy as np
import pytest

from ddfs.science.dynamics import modes, sweep
from ddfs.science.rig import RigValidationError
from tests.science.dynamics.rigs import rig
from tests.tolerances import DYN_FREQ_RTOL, DYN_SHAPE_ATOL, DYN_WEAK_COUPLING_RTOL


def test_grid_sweep_equals_per_point_solution():
    p = rig()
    Z = np.linspace(0.0, 0.3, 17)  # 17 x 16 = 272 points: large enough for the batched solver
    X = np.linspace(-0.35, 0.35, 16)
    res = sweep(p, {"Z_g": Z, "X_g": X})
    assert res.frequencies_hz.shape == (17, 16, 5)
    for i in (0, 5, 16):
        for j in (0, 7, 15):
            ref = modes(p, Z_g=Z[i], X_g=X[j])
            got = res.frequencies_hz[i, j]
            np.testing.assert_allclose(np.sort(got)[1:], ref.frequencies_hz[1:], rtol=DYN_FREQ_RTOL)
            # the tracked shapes are the point's shapes, reordered and sign-flipped
            for r in range(5):
                k = int(np.argmin(np.abs(ref.frequencies_hz - got[r])))
                s = res.shapes[i, j, :, r]
                assert min(np.abs(s - ref.shapes[:, k]).max(), np.abs(s + ref.shapes[:, k]).max()) < DYN_SHAPE_ATOL


def test_one_parameter_sweep_of_any_field():
    p = rig()
    k = np.geomspace(1e7, 1e8, 5)
    res = sweep(p, {"k_e1": k})
    for i, ki in enumerate(k):
        np.testing.assert_allclose(np.sort(res.frequencies_hz[i])[1:],
                                   modes(p.with_changes(k_e1=ki)).frequencies_hz[1:], rtol=DYN_FREQ_RTOL)
    d = res.to_dict()
    assert d["parameters"] == ["k_e1"] and len(d["modes"]) == 5 and len(d["modes"][1]["frequency_hz"]) == 5


def test_tracking_follows_the_pitch_mode_through_a_near_crossing():
    # With a tiny Z_g the pitch mode is weakly coupled; sweeping k_bz drives its frequency
    # through the torsion modes. Sorting would swap curves at each crossing; tracking keeps
    # the pitch mode in one column whose frequency follows sqrt(a^2 k_bz / J_gx) / 2 pi.
    p = rig(Z_g=1e-4, X_g=0.05)
    k_bz = np.geomspace(1e6, 1e10, 300)
    res = sweep(p, {"k_bz": k_bz})
    pitch_col = int(np.argmax(res.shapes[0, 4, :] ** 2 * p.J_gx))
    pitch_share = res.shapes[:, 4, pitch_col] ** 2 * p.J_gx
    assert np.all(pitch_share > 0.9)
    f = res.frequencies_hz[:, pitch_col]
    np.testing.assert_allclose(f, np.sqrt(p.a**2 * k_bz / p.J_gx) / (2 * np.pi), rtol=DYN_WEAK_COUPLING_RTOL)
    assert np.all(np.diff(f) > 0)
    # it crossed other modes, i.e. sorting alone would have changed its position
    ranks = np.argsort(np.argsort(res.frequencies_hz, axis=1), axis=1)[:, pitch_col]
    assert ranks[0] < ranks[-1]


def test_sweep_validation():
    p = rig()
    with pytest.raises(RigValidationError) as info:
        sweep(p, {"X_g": [0.0, 0.5]})
    assert info.value.errors[0]["field"] == "X_g"
    with pytest.raises(RigValidationError):
        sweep(p, {"k_bx": [1e8, -1.0]})
    with pytest.raises(RigValidationError):
        sweep(p, {"colour": [1.0]})
    with pytest.raises(ValueError):
        sweep(p, {"Z_g": [0.0], "X_g": [0.0], "k_e1": [1e7]})
