"""Identification on records as engineers bring them (synthetic cases with a known answer
for each failure met on real files, plus the real beam FRFs, whose truth is sdypy-EMA's reading)."""

from __future__ import annotations

import numpy as np
import pytest

from ddfs.science.dynamics.mac import mac
from ddfs.science.identification import lscf
from ddfs.science.identification.hammer import process_hammer_records
from ddfs.science.identification.mode_indicators import mpc, mpd
from ddfs.science.identification.modal_extract import ModalExtractError, extract_modes, pole_from_frequency_damping
from ddfs.science.identification.mode_confirmation import IN_PLACE_NOTE, ConfirmationCriteria
from ddfs.science.identification.pole_selection import StabilityCriteria
from ddfs.science.synthesis import ModalModel
from tests.science.identification import identification_cases as cases
from tests.science.identification.test_hammer import _record, _rig_like_5dof
from tests.tolerances import (
    BEAM_901_DAMPING_WINDOW_RTOL,
    BEAM_901_MISFIT_RATIO_MAX,
    MODE_INDICATOR_ABS,
    HAMMER_VS_PLAIN_H1_RTOL,
    IDENT_FOUND_FRACTION_MIN,
    IDENT_FREQUENCY_RTOL,
    IDENT_FREQUENCY_RTOL_DAMPED,
    ROUND_OFF_RTOL,
)

GOAL = cases.GOAL


def test_goal_ninety_percent_of_modes_with_only_the_band_given():
    rng = np.random.default_rng(12)
    found = total = 0
    for case in (cases.roving_hammer_frfs(rng), cases.wide_band_frfs(rng), cases.beam_case()):
        ex = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind)
        hits = cases.frequency_matches(ex.frequencies_hz, ex.damping_ratios, case.truth, **GOAL)
        found, total = found + hits.sum(), total + hits.size
        # Frequencies of every true mode are found in each case, whatever its damping estimate.
        nearest = [np.min(np.abs(ex.frequencies_hz - fr)) / fr for fr in case.truth.natural_frequencies_hz]
        assert max(nearest) < IDENT_FREQUENCY_RTOL_DAMPED, (case.name, ex.frequencies_hz)
    assert found / total >= IDENT_FOUND_FRACTION_MIN, (found, total)


def test_default_order_follows_the_band():
    """Three modes over a band 15x its lower edge (the weak one needs order 80 with a fixed 30 % rule on
    main): the default order grows past the first step until the selection stops changing."""
    case = cases.wide_band_frfs(np.random.default_rng(12))
    auto = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max)
    assert auto.max_order > 32
    np.testing.assert_allclose(auto.frequencies_hz, case.truth.natural_frequencies_hz, rtol=IDENT_FREQUENCY_RTOL)


def test_roving_set_reports_spread_indicators_and_auto_mac():
    case = cases.roving_hammer_frfs(np.random.default_rng(12))
    ex = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind="receptance")
    assert len(ex.modes) == case.truth.natural_frequencies_hz.size
    for mode, r in zip(ex.modes, range(len(ex.modes))):
        assert mode.n_stable_orders >= StabilityCriteria().min_stable_orders
        assert 0 <= mode.frequency_std_hz < IDENT_FREQUENCY_RTOL * mode.frequency_hz
        assert mode.damping_std is not None
        # Real truth shapes: the strong modes come out real; the weakest (3.3 kHz, a hundredth of the
        # first in receptance) carries the noise, and MPC/MPD show it.
        assert (mode.mpc > 0.95 and mode.mpd < 5) if r < 2 else mode.mpc > 0.5
        shape = np.array(list(mode.shape.values()))
        assert mac(shape, case.truth.mode_shapes[:, r])[0, 0] > (0.95 if r < 4 else 0.8)
    np.testing.assert_allclose(np.diag(ex.auto_mac), 1.0)
    assert np.max(ex.auto_mac - np.eye(5)) < 0.1  # distinct modes
    assert ex.auto_mac.shape == (5, 5)
    d = ex.to_dict()
    assert d["auto_mac"] and d["stabilisation"]["columns"] and d["stabilisation"]["selection"] == "automatic"


def test_no_silent_empty_result():
    rng = np.random.default_rng(5)
    damped = cases.heavily_damped_frf(rng)
    ex = extract_modes(damped.frequency_hz, damped.H, f_min=damped.f_min, f_max=damped.f_max)
    assert not ex.modes and any("damped beyond max_damping" in w and "300" in w for w in ex.warnings), ex.warnings
    # Raising max_damping, as the warning says, keeps it.
    kept = extract_modes(damped.frequency_hz, damped.H, f_min=damped.f_min, f_max=damped.f_max,
                         stability=StabilityCriteria(max_damping=0.5, damping_tol=0.1))
    assert kept.modes and abs(kept.frequencies_hz[0] - 300) < 0.05 * 300

    outside = cases.out_of_band_frf(rng)
    ex = extract_modes(outside.frequency_hz, outside.H, f_min=outside.f_min, f_max=outside.f_max)
    assert not ex.modes and any("outside the band" in w and "1200" in w for w in ex.warnings), ex.warnings
    peak = extract_modes(outside.frequency_hz, outside.H, f_min=outside.f_min, f_max=outside.f_max, method="peak",
                         min_prominence_db=40)
    assert not peak.modes and any("min_prominence_db" in w for w in peak.warnings)
    assert ex.to_dict()["warnings"] == list(ex.warnings)


def test_cluster_rule_rejections_are_named():
    case = cases.roving_hammer_frfs(np.random.default_rng(12))
    strict = StabilityCriteria(min_stable_orders=60)
    ex = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind="receptance",
                       max_order=64, stability=strict)
    assert not ex.modes
    rule = [w for w in ex.warnings if "cluster rule" in w]
    assert rule and "1069" in rule[0] and "min_stable_orders = 60" in rule[0] and "pick poles" in rule[0]


def test_picked_poles_are_the_modes():
    case = cases.roving_hammer_frfs(np.random.default_rng(12))
    picks = pole_from_frequency_damping([1069.0, 2300.0], [0.025, 0.06])
    ex = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind="receptance", poles=picks)
    np.testing.assert_allclose(ex.frequencies_hz, [1069.0, 2300.0], rtol=ROUND_OFF_RTOL)
    np.testing.assert_allclose(ex.damping_ratios, [0.025, 0.06], rtol=ROUND_OFF_RTOL)
    assert ex.modes[0].n_stable_orders > 0 and ex.modes[0].frequency_std_hz is not None  # on a column
    assert ex.stabilisation.to_dict()["selection"] == "picked" and ex.fit_frf is not None
    with pytest.raises(ModalExtractError, match="inside"):
        extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, poles=pole_from_frequency_damping([5000.0], [0.02]))


def test_mode_indicators():
    assert mpd(np.array([1.0, -2.0, 0.5])) == pytest.approx(0.0, abs=MODE_INDICATOR_ABS)
    assert mpd(np.array([1.0, -2.0, 0.5]) * np.exp(0.7j)) == pytest.approx(0.0, abs=MODE_INDICATOR_ABS)  # a rotated real mode
    assert mpd(np.array([1.0, 1.0j])) == pytest.approx(45.0, rel=0, abs=MODE_INDICATOR_ABS)  # two equal components 90 degrees apart
    assert mpc(np.array([1.0, 1.0j])) == pytest.approx(0.0, abs=MODE_INDICATOR_ABS)
    # One MAC kernel: the identification module no longer has its own.
    assert not hasattr(lscf, "mac")
    assert mac(np.array([1.0, 2.0]), np.array([[2.0, 1.0], [4.0, 0.0]])).shape == (1, 2)


# --- impact records ---------------------------------------------------------------------


def _hammer(case, **kw):
    rec = case.record
    return process_hammer_records([rec.to_measurement()], force_channel="force", response_channels=list(rec.response_names), **kw)


def _vs_plain_h1(case, result, force_offset_n=0.0):
    rec = case.record
    hit = result.hits[0]
    first = int(round((hit.trigger_time_s - hit.pre_trigger_s) * rec.sample_rate_hz))
    n = int(round(result.block_length_s * rec.sample_rate_hz))
    force = rec.force_n[first:first + n] - force_offset_n
    ref = cases.plain_h1(force, rec.responses[:, first:first + n])
    f = np.fft.rfftfreq(n, 1 / rec.sample_rate_hz)
    band = (f >= case.f_min) & (f <= case.f_max)
    return np.max(np.abs(result.frf.H[:, 0, band] - ref[:, band]) / np.abs(ref[:, band]))


@pytest.mark.parametrize("fs, hit_sample", [(20_000.0, 3), (51_200.0, 10), (60_000.0, 19), (51_200.0, 0)])
def test_impact_in_the_first_samples_is_processed_with_the_defaults(fs, hit_sample):
    case = cases.early_impact_record(np.random.default_rng(hit_sample), sample_rate_hz=fs, hit_sample=hit_sample)
    result = _hammer(case)
    hit = result.hits[0]
    assert result.n_accepted == 1 and result.block_adaptive
    assert hit.pre_trigger_s <= 20 / fs and result.block_length_s > 0.99
    # A noise-free force is exactly zero after the pulse, as an acquisition's force window leaves it.
    assert hit.force_offset_n == 0.0 and hit.force_windowed
    assert _vs_plain_h1(case, result) < HAMMER_VS_PLAIN_H1_RTOL


def test_offset_comes_from_before_the_onset_only():
    """An uncompensated offset with a short pre-trigger: the mean must not take in the rising edge."""
    case = cases.early_impact_record(np.random.default_rng(3), hit_sample=40, force_offset_n=0.8)
    result = _hammer(case)
    hit = result.hits[0]
    assert hit.force_offset_n == pytest.approx(0.8, rel=ROUND_OFF_RTOL) and "samples before the pulse onset" in hit.offset_source
    assert _vs_plain_h1(case, result, force_offset_n=0.8) < HAMMER_VS_PLAIN_H1_RTOL


def test_force_windowed_record_is_not_windowed_twice():
    case = cases.early_impact_record(np.random.default_rng(4), hit_sample=10, force_windowed=True)
    result = _hammer(case, force_window_s=1e-4)  # shorter than the pulse: applying it would cut the pulse
    hit = result.hits[0]
    assert hit.force_windowed and "windowed by the acquisition" in hit.offset_source
    assert _vs_plain_h1(case, result) < HAMMER_VS_PLAIN_H1_RTOL
    assert result.to_dict()["hits"][0]["force_windowed"] is True


def test_adaptive_blocks_keep_double_hits_and_overloads_with_reasons():
    model = _rig_like_5dof()
    rec = _record(model, seed=3, double_hit=(1, 0.004, 0.4))
    clean_peak = np.abs(_record(model, seed=4, noise_percent=0.0).responses[2]).max()
    clipped = _record(model, seed=4, clip_levels={"acc2": 0.5 * clean_peak})
    result = process_hammer_records([rec.to_measurement(), clipped.to_measurement()], force_channel="force",
                                    response_channels=list(rec.response_names))
    first = [h for h in result.hits if h.record_index == 0]
    assert [h.accepted for h in first] == [True, False, False, True, True, True]
    assert first[1].reason.startswith("double hit") and "force window" in first[2].reason
    assert all(not h.accepted and h.reason.startswith("overload: acc2") for h in result.hits if h.record_index == 1)
    # Five hits spaced 2.48 s: every block runs to the next hit's pre-trigger (whole samples).
    assert result.block_length_s == pytest.approx(2.48, abs=1.0 / result.sample_rate_hz) and result.frf.n_averages == 4


def test_noise_columns_of_a_too_high_order_are_candidates_with_a_reason():
    """At order 160 on a white noise floor, noise poles form stable columns. The data do not confirm
    them (each explains a few lines' worth of noise power, far below min_contribution); they are listed
    as candidates, each with its reason, and the warnings count them. Without the data's tests
    (every threshold 0, no refinement) they were reported as modes."""
    case = cases.wide_band_frfs(np.random.default_rng(12))
    ex = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, max_order=160)
    np.testing.assert_allclose(ex.frequencies_hz, case.truth.natural_frequencies_hz, rtol=IDENT_FREQUENCY_RTOL)
    rejected = [c for c in ex.candidates if c.verdict == "rejected"]
    assert len(rejected) >= 5
    for c in rejected:
        assert c.reasons and c.quality is not None
        if c.reasons[0] == IN_PLACE_NOTE:  # merged into a noise column: judged in its place, with reasons of its own
            assert "it was merged into is no mode" in c.reasons[1] and len(c.reasons) > 2, c.reasons
        elif c.quality.contribution < ConfirmationCriteria().min_contribution:
            assert "min_contribution = 20" in c.reasons[0]
    assert max(c.quality.contribution for c in rejected) < 0.75 * ConfirmationCriteria().min_contribution  # a margin, not a tie
    assert min(m.quality.contribution for m in ex.modes) > 5 * ConfirmationCriteria().min_contribution
    assert any(f"{len([c for c in ex.candidates if c.verdict in ('rejected', 'merged')])} stable column(s) not confirmed" in w
               for w in ex.warnings)
    blind = ConfirmationCriteria(min_contribution=0, min_share=0, min_peak_db=0, min_coherence=0, min_mpc=0, merge_half_widths=0,
                                 refine=False)
    kept = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, max_order=160, confirmation=blind)
    assert len(kept.modes) > len(ex.modes) + 5  # what the tests removed


def test_short_pre_trigger_offset_leaves_out_the_rising_edge():
    """The issue's bias: a 2 ms pulse, a 0.8 N offset and a pre-trigger that ends on the pulse's rising
    edge. The offset comes from the samples before the onset only, so nothing of the impulse is removed."""
    case = cases.early_impact_record(np.random.default_rng(3), hit_sample=40, force_offset_n=0.8, pulse_duration_s=2e-3)
    result = _hammer(case, block_length_s=0.99, pre_trigger_s=0.0008)
    hit = result.hits[0]
    assert hit.force_offset_n == pytest.approx(0.8, rel=ROUND_OFF_RTOL)  # the mean of noise-free samples
    assert _vs_plain_h1(case, result, force_offset_n=0.8) < HAMMER_VS_PLAIN_H1_RTOL


def test_beam_901_hz_damping_is_fixed_by_its_frfs_and_sdypy_own_lsfd_prefers_the_products():
    """The beam's 901 Hz mode (half-power band 1-2 lines at 1 Hz) misses the 30 % damping goal against
    sdypy-EMA's reading (0.054 % at its order 60; 0.035-0.081 % over its orders 50-200, rising), so is
    that damping determined by the data? The product's refinement (local LSFD of the mode's window,
    the other modes held) lands at the same damping from sdypy's pole, from the product's and from
    0.2 %, on windows of +-6, 10 and 15 lines; and sdypy-EMA's own LSFD on the window fits the FRFs
    better with the product's pole than with its own (``bench/beam_901_damping.py`` prints the other
    estimates: circle fit, local rational fits, both LSCFs by order, a synthetic 0.054 % mode)."""
    import warnings

    from sdypy import EMA

    from ddfs.science.identification.lscf import pole_frequency_damping
    from ddfs.science.identification.pole_refinement import refine_pole

    f, H = cases.beam_frfs()
    truth = cases.beam_case().truth
    r = cases.BEAM_PEAKS_HZ.index(901)
    ex = extract_modes(f, H, f_min=20.0, f_max=1000.0, frf_kind="accelerance")
    k = int(np.argmin(np.abs(ex.frequencies_hz - truth.natural_frequencies_hz[r])))
    f_ours, z_ours = ex.frequencies_hz[k], ex.damping_ratios[k]
    near = np.abs(ex.frequencies_hz - f_ours) < 60
    near[k] = False
    others = pole_from_frequency_damping(ex.frequencies_hz[near], ex.damping_ratios[near])
    starts = [(truth.natural_frequencies_hz[r], truth.damping_ratios[r]), (f_ours, z_ours), (f_ours, 0.002)]
    for f0, z0 in starts:
        for half in (6, 10, 15):
            window = np.abs(f - f_ours) <= half
            refined = refine_pole(f[window], H[:, window], complex(pole_from_frequency_damping(f0, z0)), others,
                                  kind="accelerance", max_damping=0.3)
            assert refined.refined, refined.note
            _, zeta = pole_frequency_damping(np.array([refined.pole]))
            assert zeta[0] == pytest.approx(z_ours, rel=BEAM_901_DAMPING_WINDOW_RTOL), (f0, z0, half)

    peer = EMA.Model(frf=H, freq=f, lower=20, upper=1000, pol_order_high=60, frf_form="accelerance")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        peer.get_poles(show_progress=False)
        peer.select_closest_poles(list(cases.BEAM_PEAKS_HZ))
    theirs = cases.sdypy_window_misfit(peer, r, cases.sdypy_own_pole(peer, r), 891, 911)
    ours = cases.sdypy_window_misfit(peer, r, complex(pole_from_frequency_damping(f_ours, z_ours)), 891, 911)
    assert ours < BEAM_901_MISFIT_RATIO_MAX * theirs, (ours, theirs)
