"""Peak picking with half-power damping on exact FRFs and on the real beam."""

import numpy as np
import pytest

from ddfs.science.dynamics.mac import mac
from ddfs.science.identification.modal_extract import extract_modes
from ddfs.science.identification.peak_picking import PeakPickingError, pick_peaks
from ddfs.science.synthesis import modal_model_from_mk, synthesize_frf
from tests.tolerances import BEAM_FREQUENCY_RTOL, MODAL_PEAK_DAMPING_RTOL, MODAL_PEAK_FREQUENCY_RTOL, MODAL_SHAPE_MAC_MIN
from tests.science.identification.test_lscf import BEAM_NOMINAL_HZ, _beam


def _separated_modes():
    k = [4e5, 3e5, 3.2e5, 2e5, 2.5e5]
    K = np.zeros((5, 5))
    K[0, 0] = k[0]
    for i in range(1, 5):
        K[i - 1 : i + 1, i - 1 : i + 1] += k[i] * np.array([[1, -1], [-1, 1]])
    return modal_model_from_mk(np.diag([2.0, 1.5, 1.0, 1.2, 0.8]), K, 0.02)


def test_half_power_damping_on_exact_receptance():
    model = _separated_modes()
    f = np.arange(0, 200, 0.25)
    H = synthesize_frf(model, f, inputs=[0], kind="receptance")[:, 0, :]
    peaks = pick_peaks(f, H, f_min=5, f_max=180, n_modes=5, min_prominence_db=3.0)
    found = np.array([p.frequency_hz for p in peaks])
    np.testing.assert_allclose(found, model.natural_frequencies_hz, rtol=MODAL_PEAK_FREQUENCY_RTOL)
    # Half power holds for the isolated modes 1-3; modes 4 and 5 (122, 144 Hz) overlap enough that
    # their half-power bands are widened by the neighbour (+11 %, +16 %): the method's known bias.
    damping = np.array([p.damping_ratio for p in peaks])
    np.testing.assert_allclose(damping[:3], model.damping_ratios[:3], rtol=MODAL_PEAK_DAMPING_RTOL)
    assert np.all(damping[3:] > model.damping_ratios[3:])
    for r, p in enumerate(peaks[:3]):  # the overlapping pair's FRF columns mix both shapes
        assert mac(p.shape, model.mode_shapes[:, r])[0, 0] > MODAL_SHAPE_MAC_MIN


def test_peak_method_through_extract_modes_on_beam():
    f, H = _beam()
    result = extract_modes(f, H, f_min=20, f_max=1000, method="peak", n_modes=6, channel_names=["p1", "p2", "p3"])
    np.testing.assert_allclose(result.frequencies_hz, BEAM_NOMINAL_HZ, rtol=BEAM_FREQUENCY_RTOL)
    d = result.to_dict()
    assert d["stabilisation"]["method"] == "peak" and len(d["modes"]) == 6


def test_bad_arguments():
    with pytest.raises(PeakPickingError, match="n_modes"):
        pick_peaks(np.arange(10.0), np.ones((1, 10)), f_min=0, f_max=9, n_modes=0)
    with pytest.raises(PeakPickingError, match="frf must be"):
        pick_peaks(np.arange(10.0), np.ones((1, 11)), f_min=0, f_max=9)
