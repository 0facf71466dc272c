"""The peak search (issue 24): where a clear, coherent peak of the measured FRFs is left unexplained by the
modes of the band's diagram, a local diagram looks again, and what it finds is a mode only when the same
confirmation accepts it; peaks searched and not confirmed are candidates with their reasons."""

from __future__ import annotations

import re

import numpy as np
import pytest

from ddfs.science.identification.lscf import LscfError, LscfEstimator, pole_frequency_damping, zoom_orders
from ddfs.science.identification.modal_extract import extract_modes
from ddfs.science.identification.mode_confirmation import ConfirmationCriteria, _failures, weighted_coherence
from ddfs.science.identification.peak_search import SEARCH_NOTE
from ddfs.science.identification.residual_peaks import (SEARCH_MIN_MISS_NOISE, SEARCH_MISS_NOISE_TAIL, difference_noise_power,
                                                        difference_residuals, line_noise, miss_noise_gate, noise_frfs,
                                                        unexplained_peaks)
from ddfs.science.synthesis import ModalModel, synthesize_frf
from tests.science.identification import identification_cases as cases
from tests.science.identification.test_real_impact_sets import _extract
from tests.tolerances import (IDENT_FREQUENCY_RTOL, MODAL_NOISE_FREE_DAMPING_RTOL, MODAL_NOISE_FREE_FREQUENCY_RTOL,
                              NOISE_GATE_FALSE_ALARM_FACTOR, ROUND_OFF_RTOL)


def test_a_local_diagram_resolves_a_lightly_damped_mode_in_a_narrow_window_at_3_khz():
    """40 lines at 3.1 kHz: the band normalisation of the global estimator carries order 2 at most there;
    the centred window carries the mode (0.05 %) from order 4 (a pole for it, one for its neighbour's tail)."""
    model = ModalModel(np.array([3035.0, 3108.8]), np.array([0.0002, 0.0005]), np.array([[1.0, 0.3]]))
    f = np.arange(0.0, 4001.0, 1.0)
    H = synthesize_frf(model, f, inputs=[0], kind="accelerance")[:, 0, :]
    assert LscfEstimator(f, H, f_min=3089.0, f_max=3129.0, max_order=12).max_order <= 2
    orders = zoom_orders(f, H, f_min=3089.0, f_max=3129.0, max_order=12)
    assert [o.order for o in orders] == [2, 4, 6, 8, 10, 12]
    for o in orders[1:]:
        fn, zeta = pole_frequency_damping(o.poles)
        k = int(np.argmin(np.abs(fn - 3108.8)))
        assert abs(fn[k] - 3108.8) <= MODAL_NOISE_FREE_FREQUENCY_RTOL * 3108.8, (o.order, fn)
        assert abs(zeta[k] - 0.0005) <= MODAL_NOISE_FREE_DAMPING_RTOL * 0.0005, (o.order, zeta)


def test_the_real_hits_3108_hz_mode_comes_from_the_peak_search_and_the_peaks_it_did_not_confirm_are_candidates():
    case, ex = cases.pyfrf_hits_case(), _extract()
    without = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind,
                            coherence=cases.pyfrf_hits_frf().multiple_coherence, n_averages=cases.pyfrf_hits_frf().n_averages,
                            confirmation=ConfirmationCriteria(search_peaks=False))
    assert not np.any(np.abs(without.frequencies_hz - 3108.8) < IDENT_FREQUENCY_RTOL * 3108.8), without.frequencies_hz
    found = [m for m in ex.modes if m.found_by == "peak search"]
    assert [round(m.frequency_hz) for m in found] == [3109], ex.frequencies_hz
    mode = found[0]
    assert mode.verdict == "accepted" and mode.reasons[0].startswith(SEARCH_NOTE) and mode.quality.n_stable_orders >= 3
    assert mode.to_dict()["reasons"] == list(mode.reasons)
    k = [m.frequency_hz for m in ex.modes].index(mode.frequency_hz)
    assert ex.to_dict()["stabilisation"]["selected"][k]["order"] is None  # no column of the band's diagram
    # The peaks at 824 Hz (a decaying component of every hit, not in the truth) and 1521 Hz (the close
    # component beside 1518 Hz) were searched: candidates, each with the test it failed.
    searched = {int(re.search(r"peak at (\d+) Hz", c.reasons[0]).group(1)): c for c in ex.candidates if c.found_by == "peak search"}
    assert set(searched) == {824, 1521}, sorted(searched)
    assert "do not locate it" in " ".join(searched[824].reasons)
    assert "does not own the peak it was searched for" in " ".join(searched[1521].reasons)
    assert any("peak search found no mode" in w for w in ex.warnings) and any("found by the peak search" in w for w in ex.warnings)


def test_a_diagram_of_too_low_an_order_gains_a_true_mode_from_the_peak_search_and_nothing_else():
    """The roving set at order 10: the diagram holds 1069 Hz only; the clear peak at 1950 Hz is searched and
    confirmed, the others (2-6 % damped, 2300-3300 Hz) show no peak the model misses by a quarter of its power."""
    case = cases.roving_hammer_frfs(np.random.default_rng(12))
    kw = dict(f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind, max_order=10)
    before = extract_modes(case.frequency_hz, case.H, confirmation=ConfirmationCriteria(search_peaks=False), **kw)
    after = extract_modes(case.frequency_hz, case.H, **kw)
    assert len(after.modes) == len(before.modes) + 1
    assert [m.found_by for m in after.modes].count("peak search") == 1
    truth = case.truth.natural_frequencies_hz
    assert not cases.unpaired_modes(after.frequencies_hz, truth), after.frequencies_hz
    hits = cases.frequency_matches(after.frequencies_hz, after.damping_ratios, case.truth, **cases.GOAL)
    assert hits.sum() == cases.frequency_matches(before.frequencies_hz, before.damping_ratios, case.truth, **cases.GOAL).sum() + 1


def test_picked_poles_and_n_modes_are_not_searched_past():
    case = cases.roving_hammer_frfs(np.random.default_rng(12))
    kw = dict(f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind, max_order=10)
    capped = extract_modes(case.frequency_hz, case.H, n_modes=1, **kw)
    assert len(capped.modes) == 1 and any("n_modes = 1 reached" in w for w in capped.warnings)
    picked = extract_modes(case.frequency_hz, case.H, poles=[capped.stabilisation.selected_poles()[0]], **kw)
    assert len(picked.modes) == 1 and all(m.found_by == "diagram" for m in picked.modes)


def _noise_floor_case(seed: int, floor: float, n_frf: int):
    """Four modes (300-2500 Hz, 1-2 %) under a complex noise floor of ``floor`` (0.02 or 0.1) times the FRFs' RMS,
    no coherence: the reviewer's case (its floors drawn in that order from one generator)."""
    rng = np.random.default_rng(seed)
    model = ModalModel(np.array([300.0, 900.0, 1700.0, 2500.0]), np.array([0.01, 0.02, 0.01, 0.015]), rng.standard_normal((2, 4)))
    f = np.arange(0.0, 4001.0, 1.0)
    H = synthesize_frf(model, f, inputs=[0], kind="accelerance")[:, 0, :]
    rms = np.sqrt(np.mean(np.abs(H) ** 2))
    noisy = {level: H + level * rms * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) for level in (0.02, 0.1)}
    return f, noisy[floor][:n_frf]


def test_without_coherence_the_ripples_of_a_noise_floor_are_not_searched():
    """A single FRF, floor 10 %: before the noise gate without coherence (the data's own noise around the peak),
    363 ripples of 6 dB or more were searched, 124 candidates and a 44,000-character warning came of them."""
    f, H = _noise_floor_case(0, 0.1, 1)
    ex = extract_modes(f, H, f_min=100.0, f_max=3500.0, frf_kind="accelerance")
    assert not [c.frequency_hz for c in ex.candidates if c.found_by == "peak search"]
    assert not any("peak search" in w for w in ex.warnings), [w[:200] for w in ex.warnings]


def test_a_peak_the_synthesis_has_beside_it_is_the_models_error_not_a_missing_mode():
    """The misfit is two-sided: where the model's own peak stands one line beside the data's, it misses the
    data's peak by far more than a quarter of its power, yet no mode is missing there."""
    f = np.arange(0.0, 200.0, 1.0)
    power = np.ones_like(f)
    power[100] = 100.0
    shifted = np.ones_like(f)
    shifted[101] = 100.0
    common = dict(explained_half_widths=1.5, data_noise_power=np.full_like(f, 1e-3))
    assert [p.frequency_hz for p in unexplained_peaks(f, power, power + shifted, np.zeros(0), **common)] == [100.0]
    assert unexplained_peaks(f, power, power + shifted, np.zeros(0), synthesis_power=shifted, **common) == []
    # A model that stands above the data but has no peak there (the real hits at 3108.8 Hz) does not explain it.
    assert [p.frequency_hz for p in unexplained_peaks(f, power, np.full_like(f, 500.0), np.zeros(0),
                                                      synthesis_power=np.full_like(f, 400.0), **common)] == [100.0]


def test_a_near_miss_the_peak_search_found_as_a_mode_is_not_also_to_be_picked():
    """The reviewer's sweep (close pair at 1137/1145 Hz, order 10): the search adds 300 and 1800 Hz, whose band
    columns were near misses the data would confirm; they were listed as "pick it" and warned of as well."""
    rng = np.random.default_rng(0)
    fa, gap, za, zb = rng.uniform(500, 1500), rng.uniform(1.0, 4.0), rng.uniform(0.003, 0.02), rng.uniform(0.0005, 0.005)
    fns, zs = np.array([300.0, fa, fa * (1 + gap * za), 1800.0]), np.array([0.01, za, zb, 0.01])
    amps = np.array([1.0, 1.0, rng.uniform(0.05, 0.5), 1.0])
    shapes = rng.standard_normal((int(rng.integers(1, 4)), 4)) * amps
    f = np.arange(0.0, 2001.0, 0.5)
    H = synthesize_frf(ModalModel(fns, zs, shapes), f, inputs=[0], kind="accelerance")[:, 0, :]
    H = H + 1e-3 * np.sqrt(np.mean(np.abs(H) ** 2)) * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape))
    ex = extract_modes(f, H, frf_kind="accelerance", f_min=100.0, f_max=2000.0, max_order=10)
    added = [m.frequency_hz for m in ex.modes if m.found_by == "peak search"]
    assert [round(v, -2) for v in added] == [300.0, 1800.0], ex.frequencies_hz
    assert not cases.unpaired_modes(ex.frequencies_hz, fns), ex.frequencies_hz
    to_pick = [c.frequency_hz for c in ex.candidates if "pick it" in " ".join(c.reasons)]
    assert not [v for v in to_pick if np.min(np.abs(np.array(added) - v)) <= 0.01 * v], to_pick
    same = [c for c in ex.candidates if c.verdict == "not stable" and "the peak search found the mode at" in " ".join(c.reasons)]
    assert len(same) == 2, [(c.frequency_hz, c.reasons) for c in ex.candidates]
    assert not any("the data confirm the columns at" in w for w in ex.warnings), ex.warnings


def test_a_diagram_that_accepts_no_mode_is_still_searched():
    """Four clear modes at order 6: no pole of the band's diagram is stable, so no mode was accepted and, the
    model being None, nothing was searched; the model is now 0 there, and each peak is searched and confirmed."""
    rng = np.random.default_rng(0)
    fns = np.array([400.0, 1000.0, 1600.0, 1900.0])
    model = ModalModel(fns, np.array([0.01, 0.01, 0.01, 0.005]), 0.5 + rng.random((3, 4)))
    f = np.arange(0.0, 2001.0, 1.0)
    H = synthesize_frf(model, f, inputs=[0], kind="accelerance")[:, 0, :]
    H = H + 1e-3 * np.sqrt(np.mean(np.abs(H) ** 2)) * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape))
    off = extract_modes(f, H, frf_kind="accelerance", f_min=100.0, f_max=2000.0, max_order=6,
                        confirmation=ConfirmationCriteria(search_peaks=False))
    assert not off.modes
    ex = extract_modes(f, H, frf_kind="accelerance", f_min=100.0, f_max=2000.0, max_order=6)
    assert [m.found_by for m in ex.modes] == ["peak search"] * 4
    assert not cases.unpaired_modes(ex.frequencies_hz, fns), ex.frequencies_hz
    assert np.all(np.abs(ex.frequencies_hz - fns) <= IDENT_FREQUENCY_RTOL * fns), ex.frequencies_hz


def test_a_nan_coherence_of_one_frf_at_the_peak_is_unknown_not_infinite_noise():
    """The roving set at order 10 with a coherence of 0.99 and one FRF's NaN at the 1950 Hz peak line: that NaN
    made the line's H1 random error infinite, which the window's mean carried into every pole there, and the true
    1950 Hz mode "explains 0 lines' worth of noise power"."""
    case = cases.roving_hammer_frfs(np.random.default_rng(12))
    coherence = np.full(case.H.shape, 0.99)
    k = int(np.argmin(np.abs(case.frequency_hz - 1950.0)))
    coherence[0, k] = np.nan
    ex = extract_modes(case.frequency_hz, case.H, frf_kind=case.kind, max_order=10, f_min=800.0, f_max=4000.0,
                       coherence=coherence, n_averages=10)
    assert np.any(np.abs(ex.frequencies_hz - 1950.0) <= IDENT_FREQUENCY_RTOL * 1950.0), ex.frequencies_hz
    assert not cases.unpaired_modes(ex.frequencies_hz, case.truth.natural_frequencies_hz), ex.frequencies_hz


def test_zoom_orders_refuses_an_order_its_window_does_not_determine():
    """Complex coefficients need 2 n + 1 lines for order n on one FRF: 10 lines carry order 4. Before, the guard
    (2 n_lines >= n + 1) let 10 lines return order 18's underdetermined poles without a word."""
    model = ModalModel(np.array([300.0]), np.array([0.005]), np.array([[1.0]]))
    f = np.arange(0.0, 401.0, 1.0)
    H = synthesize_frf(model, f, inputs=[0], kind="accelerance")[:, 0, :]
    assert [o.order for o in zoom_orders(f, H, f_min=295.0, f_max=304.0, max_order=4)] == [2, 4]
    with pytest.raises(LscfError, match="2 n \\+ 1 lines"):
        zoom_orders(f, H, f_min=295.0, f_max=304.0, max_order=18)


def test_a_window_of_zero_filled_lines_is_refused_with_a_note_and_the_extraction_succeeds():
    """The second reviewer's case: one FRF, a mode at 300 Hz, zeros on 601-720 Hz but one line at 651 Hz. That
    lone line is a clear, unexplained peak; its window's normal equations are exactly singular (M, from the data,
    not R, the window's geometry), and numpy's LinAlgError failed the extraction as an internal error."""
    f = np.arange(1.0, 1001.0, 1.0)
    w = 2j * np.pi * f
    s = -0.01 * 2 * np.pi * 300.0 + 2j * np.pi * 300.0
    H = (w**2 * (1 / (w - s) + 1 / (w - np.conj(s))))[None, :] * (1 + 1e-3 * np.random.default_rng(0).standard_normal(f.size))
    H[:, 600:720] = 0
    H[:, 650] = H[0, 300]
    ex = extract_modes(f, H, frf_kind="accelerance", max_order=8, f_min=50.0, f_max=950.0)
    assert len(ex.modes) == 1 and abs(ex.frequencies_hz[0] - 300.0) <= IDENT_FREQUENCY_RTOL * 300.0, ex.frequencies_hz
    note = [w for w in ex.warnings if "found no column" in w]
    assert len(note) == 1 and "651 Hz" in note[0] and "do not determine the denominator of order 2" in note[0], ex.warnings



def test_a_nan_coherence_line_has_zero_weight_and_is_unknown_not_zero():
    """One NaN line made the |H|^2-weighted coherence over a mode's half-power band NaN, which no `<` test fails
    (the mode's coherence test was off) and the peak search printed "coherence nan"; extract_modes had made the NaN
    a coherence of 0, which pulled the mode's coherence down by that line's weight instead."""
    H = np.array([[1.0, 2.0, 1.0], [1.0, 1.0, 1.0]])
    assert weighted_coherence(np.array([[0.2, np.nan, 0.2], [0.2, 0.2, 0.2]]), H) == pytest.approx(0.2, rel=ROUND_OFF_RTOL)
    np.testing.assert_allclose(weighted_coherence(np.array([[0.2, np.nan, 0.2], [0.4, np.nan, 0.4]]), H, axis=0),
                               [0.3, np.nan, 0.3], rtol=ROUND_OFF_RTOL)
    # The roving set at order 10, coherence 0.99 but one FRF's NaN at the 1069 Hz mode's peak line.
    case = cases.roving_hammer_frfs(np.random.default_rng(12))
    coherence = np.full(case.H.shape, 0.99)
    coherence[0, int(np.argmin(np.abs(case.frequency_hz - 1069.0)))] = np.nan
    ex = extract_modes(case.frequency_hz, case.H, frf_kind=case.kind, max_order=10, f_min=800.0, f_max=4000.0,
                       coherence=coherence, n_averages=10)
    mode = [m for m in ex.modes if abs(m.frequency_hz - 1069.0) <= IDENT_FREQUENCY_RTOL * 1069.0]
    assert len(mode) == 1 and mode[0].quality.coherence == pytest.approx(0.99, rel=ROUND_OFF_RTOL), [m.quality.coherence for m in ex.modes]


def test_an_all_zero_band_is_a_clear_error_not_numpys_linalgerror():
    """The band estimator solves the same data-dependent system as zoom_orders: FRFs that are zero over the whole
    band make it singular, and numpy's LinAlgError failed the extraction as an internal error."""
    f = np.arange(1.0, 1001.0, 1.0)
    with pytest.raises(LscfError, match="do not determine the denominator of order 2"):
        extract_modes(f, np.zeros((1, f.size), dtype=complex), frf_kind="accelerance", max_order=8, f_min=50.0, f_max=950.0)


def test_the_noise_gate_of_n_frfs_is_one_frfs_tail_probability():
    """The misfit of a line where only noise is missed, summed over two FRFs of equal noise, is Gamma(2) about its
    mean: P(> t) = exp(-2 t) (1 + 2 t), which at the gate must equal one FRF's exp(-SEARCH_MIN_MISS_NOISE)."""
    assert miss_noise_gate(1.0) == SEARCH_MIN_MISS_NOISE
    t = miss_noise_gate(2.0)
    assert np.exp(-2 * t) * (1 + 2 * t) == pytest.approx(np.exp(-SEARCH_MIN_MISS_NOISE), rel=ROUND_OFF_RTOL)
    assert noise_frfs(np.array([0.5, 0.5])) == 2.0 and noise_frfs(np.array([1.0, 0.0])) == 1.0
    assert noise_frfs(np.array([0.5, np.nan, 0.5])) == 2.0  # an unknown FRF's noise is left out


def test_against_the_median_of_the_noise_around_the_gate_is_the_same_tail_probability():
    """The noise the data show around a peak is a median, theta gamma.median(nu) for a misfit Gamma(nu, theta): the
    gate in its units is gamma.isf(tail, nu) / gamma.median(nu), at which the misfit exceeds it with the same tail
    probability as the mean's gate (read against the mean's gate, the median applied 9.5e-7 for one FRF)."""
    import scipy.stats

    for nu in (1.0, 2.0, 10.0):
        exceeded = scipy.stats.gamma.sf(miss_noise_gate(nu, median=True) * scipy.stats.gamma.median(nu), nu)
        assert exceeded == pytest.approx(SEARCH_MISS_NOISE_TAIL, rel=ROUND_OFF_RTOL)
        assert scipy.stats.gamma.sf(miss_noise_gate(nu) * nu, nu) == pytest.approx(SEARCH_MISS_NOISE_TAIL, rel=ROUND_OFF_RTOL)
    assert miss_noise_gate(1.0, median=True) == pytest.approx(SEARCH_MIN_MISS_NOISE / np.log(2), rel=ROUND_OFF_RTOL)
    # noise all FRFs share is one FRF's, whatever the FRFs' powers say
    assert noise_frfs(np.array([0.5, 0.5]), np.ones((2, 2))) == 1.0 and noise_frfs(np.array([0.5, 0.5]), np.eye(2)) == 2.0


#: The Monte Carlo's tail: about 90 false alarms in its 8,750 lines per case (the gate's own tail, 2e-9, is
#: not measurable; the gate is the same law's level at any tail).
_MC_TAIL = 1e-2


def _false_alarms(rng, n_frfs, *, shared, median, records=250, n_f=401):
    """The rate over _MC_TAIL at which pure complex noise of unit power per FRF passes the gate (line_noise, as
    unexplained_peaks reads it) at every 10th line: ``shared``, one noise for all FRFs in their own phases (a common
    force channel); ``median``, against the median of the data around (no coherence), else the stated random error."""
    f = np.arange(n_f, dtype=float)
    passed = lines = 0
    for _ in range(records):
        e = (rng.standard_normal((n_frfs, n_f)) + 1j * rng.standard_normal((n_frfs, n_f))) / np.sqrt(2)
        if shared:
            e = e[:1] * np.exp(1j * rng.uniform(0.0, 2 * np.pi, (n_frfs, 1)))
        misfit = np.sum(np.abs(e) ** 2, axis=0)
        noise = (dict(data_noise_power=difference_noise_power(e, per_frf=True)) if median
                 else dict(random_error_power=np.ones((n_frfs, n_f))))
        for k in range(30, n_f - 30, 10):
            at = line_noise(f, k, 1.0, noise_residuals=difference_residuals(e), tail=_MC_TAIL, **noise)
            passed += misfit[k] >= at.gate * at.noise
            lines += 1
    return passed / lines / _MC_TAIL


@pytest.mark.parametrize("median", [False, True], ids=["stated mean", "median around"])
@pytest.mark.parametrize("n_frfs, shared", [(1, False), (2, False), (10, False), (2, True), (10, True)],
                         ids=["1 FRF", "2 FRFs", "10 FRFs", "2 FRFs, one force", "10 FRFs, one force"])
def test_on_pure_noise_the_gate_passes_at_its_tail_probability(n_frfs, shared, median):
    """Pure noise (no mode: the misfit is the data) passes the gate at the tail it names, within
    NOISE_GATE_FALSE_ALARM_FACTOR, for 1, 2 and 10 FRFs, against the stated mean and against the median around, and
    where the FRFs share one noise (a force channel common to all): their correlation on the window says so
    (noise_correlation), the noise is one FRF's. Taken as independent, the shared noise of ten FRFs passed 15 times
    the tail; against the median, one FRF's passed 5.4 times (the mean's gate)."""
    rate = _false_alarms(np.random.default_rng(24), n_frfs, shared=shared, median=median)
    assert 1 / NOISE_GATE_FALSE_ALARM_FACTOR <= rate <= NOISE_GATE_FALSE_ALARM_FACTOR, rate


def test_a_peak_is_gated_by_the_frfs_its_noise_is_spread_over():
    """A peak missing 15 times the noise: searched when two FRFs share the noise (gate 13.8 against the median of the
    noise around, 11.6 against the stated mean), not when one FRF holds it all, nor when only the sum is given (its
    split unknown: one FRF's gate, 28.9 against the median)."""
    f = np.arange(0.0, 200.0, 1.0)
    power = np.ones_like(f)
    power[100] = 15.0
    common = dict(explained_half_widths=1.5)

    def searched(noise):
        return [p.frequency_hz for p in unexplained_peaks(f, power, power, np.zeros(0), data_noise_power=noise, **common)]

    shared = np.full((2, f.size), 0.5)
    assert searched(shared) == [100.0]
    assert searched(np.vstack([np.ones_like(f), np.zeros_like(f)])) == []
    assert searched(shared.sum(axis=0)) == []
    stated = [p.frequency_hz for p in unexplained_peaks(f, power, power, np.zeros(0), random_error_power=shared, **common)]
    assert stated == [100.0]


def test_a_true_mode_under_the_noise_of_two_frfs_is_searched_and_found():
    """The reviewer's noise-floor case, seed 2, floor 10 %, two FRFs: the 300 Hz mode's peak line misses 19.8 times the
    noise around it. Against one FRF's gate (20) it was not searched, though two FRFs' noise exceeds 20 times its mean
    with probability 1.7e-16 where one FRF's does with 2e-9; at the same tail for two FRFs (13.8 against the median of
    the noise around, the noise found spread over 2.0 FRFs) it is searched, and the local column found there is
    confirmed (299.3 Hz, 0.97 %). In the case's 24 extractions (seeds 0-5, floors 2
    and 10 %, one and two FRFs) the noise's ripples reached 7.8 times the noise with two FRFs; the other 23 give the
    same modes as before."""
    f, H = _noise_floor_case(2, 0.1, 2)
    truth = ModalModel(np.array([300.0, 900.0, 1700.0, 2500.0]), np.array([0.01, 0.02, 0.01, 0.015]), np.zeros((2, 4)))
    ex = extract_modes(f, H, f_min=100.0, f_max=3500.0, frf_kind="accelerance")
    assert cases.frequency_matches(ex.frequencies_hz, ex.damping_ratios, truth, **cases.GOAL).all(), ex.frequencies_hz
    assert not cases.unpaired_modes(ex.frequencies_hz, truth.natural_frequencies_hz), ex.frequencies_hz
    assert [round(m.frequency_hz, -1) for m in ex.modes if m.found_by == "peak search"] == [300.0], ex.frequencies_hz


def _suite_extractions():
    """(name, extraction) of every FRF case of the suite: at the order growth's choice, at order 10 (where the
    peak search adds modes to a diagram that misses them), at order 160 (noise columns) and with n_modes (the
    modes kept are judged again without the others)."""
    rng = lambda: np.random.default_rng(12)  # noqa: E731 - the seed of the other tests
    runs = [(case.name, lambda case=case, kw=kw: extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max,
                                                                frf_kind=case.kind, **kw))
            for case in (cases.roving_hammer_frfs(rng()), cases.wide_band_frfs(rng()), cases.dominant_mode_frfs(rng()),
                         cases.weak_beside_strong_frfs(rng()), cases.beam_case())
            for kw in ({}, dict(max_order=10), dict(max_order=160), dict(n_modes=2))]
    coherent = cases.low_coherence_frfs(rng())
    runs.append((coherent.name, lambda: extract_modes(coherent.frequency_hz, coherent.H, frf_kind="mobility",
                                                      coherence=coherent.coherence, n_averages=coherent.n_averages)))
    hits = cases.five_hit_records(rng())
    runs.append(("five synthetic hits", lambda: (lambda frf: extract_modes(frf.frequency_hz, frf.H.reshape(-1, frf.frequency_hz.size),
                                                                            coherence=frf.multiple_coherence.reshape(-1, frf.frequency_hz.size),
                                                                            n_averages=frf.n_averages))(cases.hits_frfs(hits))))
    runs.append((cases.pyfrf_hits_case().name, _extract))
    f, H = _noise_floor_case(2, 0.1, 2)  # the search adds its 300 Hz mode
    runs.append(("4 modes under a 10 % noise floor, 2 FRFs", lambda: extract_modes(f, H, f_min=100.0, f_max=3500.0, frf_kind="accelerance")))
    ruler = cases.ruler_case()
    runs.append((ruler.name, lambda: extract_modes(ruler.frequency_hz, ruler.H, f_min=ruler.f_min, f_max=ruler.f_max,
                                                   frf_kind=ruler.kind)))
    return runs


def test_every_reported_mode_of_every_case_passes_the_tests_with_its_final_quality_record():
    """Every mode reported, by the band's diagram or by the peak search, holds a final quality record (among the
    modes as reported) that passes the tests 1-3 it was accepted by; before, the records of the modes after the
    peak search added or moved some (and after n_modes dropped some) were not checked."""
    c = ConfirmationCriteria()
    by_search = 0
    for name, run in _suite_extractions():
        ex = run()
        for m in ex.modes:
            assert _failures(m.quality, c) == [], (name, m.frequency_hz, m.found_by, m.quality)
        by_search += sum(m.found_by == "peak search" for m in ex.modes)
    assert by_search >= 3  # the real hits' 3108.7 Hz, the roving set's 1950 Hz at order 10, the noise floor's 300 Hz
