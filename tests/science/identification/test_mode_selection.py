"""Automatic mode selection that reports only what the data confirm, the same on every machine (issue 24).

Each synthetic case reproduces a failure met on real impact tests (identification_cases); the truth
is the modal model that made the data. Every true mode must be found within the goal's tolerances
and no reported mode may be one the truth does not hold.
"""

from __future__ import annotations

import numpy as np
import pytest

from ddfs.science.identification.hammer import HammerError, process_hammer_records
from ddfs.science.identification.modal_extract import extract_modes
from ddfs.science.identification.mode_indicators import mpc, mpd
from tests.science.identification import identification_cases as cases
from tests.tolerances import (
    IDENT_FREQUENCY_RTOL_DAMPED,
    SELECTION_PERTURBED_DAMPING_RTOL,
    SELECTION_PERTURBED_FREQUENCY_RTOL,
)

GOAL = cases.GOAL
#: Relative size of the perturbation the selection must not notice (the issue's figure).
PERTURBATION = 1e-12


def _spurious(found_hz: np.ndarray, truth_hz: np.ndarray) -> list[float]:
    """Reported frequencies paired with no true mode (one-to-one, ``identification_cases.pair_modes``):
    farther than the goal's widest tolerance from every true mode, or a second one beside a true mode."""
    return cases.unpaired_modes(found_hz, truth_hz)


def _frf_cases():
    rng = lambda: np.random.default_rng(12)  # noqa: E731 - one seed per case, as the other tests
    return [cases.roving_hammer_frfs(rng()), cases.wide_band_frfs(rng()), cases.dominant_mode_frfs(rng()),
            cases.weak_beside_strong_frfs(rng())]


@pytest.mark.parametrize("case", _frf_cases(), ids=lambda c: c.name)
def test_every_true_mode_and_nothing_else(case):
    ex = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind)
    hits = cases.frequency_matches(ex.frequencies_hz, ex.damping_ratios, case.truth, **GOAL)
    assert hits.all(), (ex.frequencies_hz, ex.damping_ratios, case.truth.natural_frequencies_hz)
    assert not _spurious(ex.frequencies_hz, case.truth.natural_frequencies_hz), ex.frequencies_hz
    assert all(m.verdict == "accepted" and m.quality.contribution is not None for m in ex.modes)
    assert all(c.verdict != "accepted" and c.reasons for c in ex.candidates)  # nothing dropped silently


def _same_modes(a, b):
    assert a.frequencies_hz.shape == b.frequencies_hz.shape, (a.frequencies_hz, b.frequencies_hz)
    np.testing.assert_allclose(a.frequencies_hz, b.frequencies_hz, rtol=SELECTION_PERTURBED_FREQUENCY_RTOL)
    np.testing.assert_allclose(a.damping_ratios, b.damping_ratios, rtol=SELECTION_PERTURBED_DAMPING_RTOL)


@pytest.mark.parametrize("max_order", [None, 160])
def test_the_same_modes_under_last_digit_perturbations(max_order):
    """The data changed by 1e-12 relative (what another CPU's BLAS does to the last digits) give the
    same modes: no decision is met to the last digits. At order 160 on the wide band, a noise column
    at 102.2 Hz had a contribution of 1.8 against a threshold of 2 on one BLAS and 2.01 on another."""
    rng = np.random.default_rng(7)
    for case in _frf_cases()[1:] if max_order else _frf_cases():
        ex = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind, max_order=max_order)
        for _ in range(2):
            bump = 1 + PERTURBATION * (rng.standard_normal(case.H.shape) + 1j * rng.standard_normal(case.H.shape))
            again = extract_modes(case.frequency_hz, case.H * bump, f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind,
                                  max_order=max_order)
            _same_modes(ex, again)


def test_the_same_modes_under_last_digit_perturbations_of_the_real_beam_and_of_coherent_data():
    """The same 1e-12 perturbations on the real beam FRFs (band given) and on the low-coherence case
    with its coherence, whose band comes from the data: the same modes, and the same default band."""
    rng = np.random.default_rng(8)
    beam = cases.beam_case()
    coherent = cases.low_coherence_frfs(np.random.default_rng(12))
    runs = [(beam.frequency_hz, beam.H, dict(f_min=beam.f_min, f_max=beam.f_max, frf_kind=beam.kind)),
            (coherent.frequency_hz, coherent.H, dict(frf_kind="mobility", coherence=coherent.coherence, n_averages=coherent.n_averages))]
    for f, H, kw in runs:
        ex = extract_modes(f, H, **kw)
        for _ in range(2):
            bump = 1 + PERTURBATION * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape))
            again = extract_modes(f, H * bump, **kw)
            _same_modes(ex, again)
            assert (again.f_min_hz, again.f_max_hz) == (ex.f_min_hz, ex.f_max_hz)


def test_low_coherence_regions_give_no_modes_and_set_the_default_band():
    case = cases.low_coherence_frfs(np.random.default_rng(12))
    truth = case.truth.natural_frequencies_hz
    given = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind="mobility",
                          coherence=case.coherence, n_averages=case.n_averages)
    assert cases.frequency_matches(given.frequencies_hz, given.damping_ratios, case.truth, **GOAL).all(), given.frequencies_hz
    assert not _spurious(given.frequencies_hz, truth), given.frequencies_hz
    auto = extract_modes(case.frequency_hz, case.H, frf_kind="mobility", coherence=case.coherence, n_averages=case.n_averages)
    # The excitation is band-limited to 80-400 Hz: the band from the coherence lies inside the band
    # the response carries, and holds every mode.
    assert 20.0 < auto.f_min_hz < truth.min() and truth.max() < auto.f_max_hz < 600.0
    assert "coherence" in auto.band_source and auto.to_dict()["band"]["source"] == auto.band_source
    assert cases.frequency_matches(auto.frequencies_hz, auto.damping_ratios, case.truth, **GOAL).all(), auto.frequencies_hz
    assert not _spurious(auto.frequencies_hz, truth), auto.frequencies_hz


def test_hits_whose_rates_differ_at_the_14th_digit_are_one_rate():
    case = cases.five_hit_records(np.random.default_rng(12))
    rates = [r.sample_rate for r in case.records]
    assert len(set(rates)) > 1  # as exported: not equal as floats
    frf = cases.hits_frfs(case)
    assert frf.n_averages == 5
    ex = extract_modes(frf.frequency_hz, frf.H[:, 0, :], f_min=case.f_min, f_max=case.f_max, coherence=frf.multiple_coherence,
                       n_averages=frf.n_averages)
    assert cases.frequency_matches(ex.frequencies_hz, ex.damping_ratios, case.truth, **GOAL).all(), ex.frequencies_hz
    assert not _spurious(ex.frequencies_hz, case.truth.natural_frequencies_hz), ex.frequencies_hz
    # A real mismatch (25.6 kHz beside 25.0 kHz) is still refused, with both rates named.
    other = type(case.records[1])(channels=case.records[1].channels, sample_rate=25_000.0, meta=case.records[1].meta)
    with pytest.raises(HammerError, match=r"25600\.0 Hz.*25000\.0 Hz"):
        process_hammer_records([case.records[2], other], force_channel="force", response_channels=["acc0", "acc1"])


def test_one_channel_and_one_average_say_so():
    case = cases.wide_band_frfs(np.random.default_rng(12))
    one = extract_modes(case.frequency_hz, case.H[0], f_min=case.f_min, f_max=case.f_max)
    assert one.modes and all(m.mpd == 0.0 and m.quality.mpd_deg is None for m in one.modes)
    assert one.auto_mac.shape == (0, 0) and one.to_dict()["auto_mac"] == []
    assert mpd(np.array([0.3 + 0.4j])) == 0.0  # one component has no phase scatter
    ones = np.ones(case.H.shape)
    single = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, coherence=ones, n_averages=1)
    assert not single.coherence_informative and any("one average" in w for w in single.warnings)
    assert all(m.quality.coherence is None for m in single.modes)


def test_a_dominant_mode_split_over_two_poles_of_one_order_is_one_mode():
    """Five points of the roving set, no band given: the dominant mode, loaded differently at each point,
    takes two poles of one order 0.6 % apart (a fifth of its half-power half-width); they are one column
    and one mode, while poles of one order resolved from each other are two columns
    (test_real_impact_sets: 3007/3035 Hz, 7 half-widths apart)."""
    case = cases.dominant_mode_frfs(np.random.default_rng(12))
    ex = extract_modes(case.frequency_hz, case.H[:5], frf_kind=case.kind)
    near = np.abs(ex.frequencies_hz - 1069.0) < IDENT_FREQUENCY_RTOL_DAMPED * 1069.0
    assert near.sum() == 1 and len(ex.modes) == case.truth.natural_frequencies_hz.size, ex.frequencies_hz


def test_a_near_miss_without_a_peak_does_not_keep_the_order_growing():
    """The hits' eleven modes on one FRF (identification_cases.eleven_light_modes_one_frf): the modes
    settle by order 64, and at orders 96, 128 and 160 the diagram shows a new near miss the data would
    confirm by its share alone (1696 Hz, 5.4 % of the summed FRF, no peak; then 2862 and 2490 Hz).
    Before mode_confirmation.awaits_order the growth waited for each, ran to 160 and said the selection
    was still changing there; now a near miss without a peak of its own is listed ("pick it") and not
    waited for, and the growth ends with the same eleven modes."""
    from ddfs.science.identification.mode_confirmation import NEAR_MISS_CONFIRMED, ConfirmationCriteria

    case = cases.eleven_light_modes_one_frf(np.random.default_rng(12))
    ex = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind)
    hits = cases.frequency_matches(ex.frequencies_hz, ex.damping_ratios, case.truth, **GOAL)
    assert hits.all() and not _spurious(ex.frequencies_hz, case.truth.natural_frequencies_hz), ex.frequencies_hz
    assert ex.converged and ex.max_order < 160 and not any("still changing" in w for w in ex.warnings), (ex.max_order, ex.warnings)
    min_peak_db = ConfirmationCriteria().min_peak_db
    listed = [c for c in ex.candidates if c.verdict == "not stable" and NEAR_MISS_CONFIRMED in c.reasons]
    assert listed and all((c.quality.indicator_peak_db or 0.0) < min_peak_db for c in listed), [
        (c.frequency_hz, c.quality.indicator_peak_db) for c in listed]


def _with_a_circular_term(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Six accelerances at 1 Hz lines: two lightly damped real modes (400 Hz 0.5 %, 900 Hz 0.4 %;
    residues on one line of the complex plane) and a resonance at 650 Hz (0.5 %) whose residues have
    equal magnitudes and phases 0, 30, ..., 150 degrees over the FRFs (MPC exactly 0: no real shape
    makes it), under 0.5 % noise. Shapes: ``f (n_f,)``, ``H (6, n_f)``."""
    from ddfs.science.identification.local_lsfd import pole_term
    from ddfs.science.identification.modal_extract import pole_from_frequency_damping

    f = np.arange(0.0, 1201.0, 1.0)
    x = np.linspace(0.1, 0.9, 6)
    real_modes = [(400.0, 0.005, np.sin(np.pi * x)), (900.0, 0.004, np.sin(2 * np.pi * x))]
    H = sum(pole_term(f, complex(pole_from_frequency_damping(fr, z)), -1j * 1e3 * shape, "accelerance")
            for fr, z, shape in real_modes)
    circular = 1e3 * np.exp(1j * np.deg2rad(np.arange(6) * 30.0))
    H = H + pole_term(f, complex(pole_from_frequency_damping(650.0, 0.005)), circular, "accelerance")
    noise = (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / np.sqrt(2)
    return f, H + 0.005 * np.abs(H) * noise


def test_a_resonance_whose_residues_point_anywhere_is_no_mode_where_shapes_exist():
    """The shape test (mode_confirmation.MIN_MPC): the 650 Hz term has a peak, a column and a large
    contribution, but no near-real shape (MPC 0 among the modes): a candidate with the reason, while the
    real modes stay (MPC 1). With min_mpc = 0, or on fewer than MIN_MPC_FRFS FRFs (where a noise pole's
    MPC is above the floor too), it is a mode. Before the test existed the three were reported."""
    from ddfs.science.identification.mode_confirmation import MIN_MPC, MIN_MPC_FRFS, ConfirmationCriteria

    f, H = _with_a_circular_term(np.random.default_rng(12))
    ex = extract_modes(f, H, f_min=200.0, f_max=1100.0)
    np.testing.assert_allclose(ex.frequencies_hz, [400.0, 900.0], rtol=IDENT_FREQUENCY_RTOL_DAMPED / 10)
    assert min(m.mpc for m in ex.modes) > 1.5 * MIN_MPC  # 0.98 and 1.0
    circular = [c for c in ex.candidates if abs(c.frequency_hz - 650.0) < 1.0 and c.verdict == "rejected"]
    assert circular and any("min_mpc = 0.5" in r for r in circular[0].reasons), [(c.frequency_hz, c.reasons)
                                                                                  for c in ex.candidates]
    kept = extract_modes(f, H, f_min=200.0, f_max=1100.0, confirmation=ConfirmationCriteria(min_mpc=0.0))
    np.testing.assert_allclose(kept.frequencies_hz, [400.0, 650.0, 900.0], rtol=IDENT_FREQUENCY_RTOL_DAMPED / 10)
    two = extract_modes(f, H[:MIN_MPC_FRFS - 1], f_min=200.0, f_max=1100.0)
    assert np.any(np.abs(two.frequencies_hz - 650.0) < 1.0), two.frequencies_hz


#: What an engineer who knows the structure's damper sets ``min_mpc`` to: below the 0.44 the rejected
#: column has among the modes (0.44 on seeds 12, 1 and 2), and below the true pair's own MPC (0.32, 0.34).
COMPLEX_MODES_MIN_MPC = 0.3


def test_complex_modes_of_a_local_damper_are_rejected_by_the_default_shape_test_and_kept_with_min_mpc_lowered():
    """The counter-case of the shape test (``min_mpc``, mode_confirmation.MIN_MPC): a twin-drive gantry
    with a damper on one side only (identification_cases.local_damper_frfs: 3 FRFs, hammer at the y1
    nut, 1 % noise). The damper couples its two nut modes, 516.63 Hz (0.675 %) and 519.11 Hz (0.657 %),
    2.5 Hz apart (0.7 half-power half-widths): their true shapes are complex, MPC 0.32 and 0.34 (MPD 32
    and 24 deg); the 349.56 Hz beam mode stays real (MPC 1.0).

    Measured (AMD EPYC): with the default (0.5) the 36 dB resonance at 518 Hz is not reported at all:
    its diagram column (516.70 Hz) and the peak search's (517.91 Hz) both have MPC 0.44 among the modes,
    "below min_mpc = 0.5" (kept from min_mpc 0.43, refused at 0.45); only 349.56 Hz is a mode (MPC 0.95,
    its residues bent by the term the model lacks). With min_mpc = 0.3 the pair is one mode, 517.91 Hz,
    0.52 % (one peak, one hammer position: one reference cannot part two modes 0.7 half-widths apart),
    MPC 0.74 and MPD 18.6 deg as reported, within 0.5 % of both true frequencies and 30 % of both
    dampings; 349.56 Hz then has MPC 0.999, and nothing else is reported (the 223 Hz column, MPC 0.33, still fails its contribution and share).
    The record the column is judged on (MPC 0.44) and the one it is reported with once accepted (0.74,
    after the modes' final refinement) differ: with min_mpc between them it is refused as complex
    while its reported shape would pass."""
    from ddfs.science.identification.mode_confirmation import MIN_MPC, ConfirmationCriteria

    case = cases.local_damper_frfs(np.random.default_rng(12))
    _, shapes = cases.complex_modes(*cases.local_damper_structure())
    true_mpc = [mpc(shapes[:, r]) for r in range(shapes.shape[1])]
    assert max(true_mpc[1:]) < MIN_MPC < true_mpc[0], true_mpc  # 0.32, 0.34; 1.0
    beam_hz, pair_hz = case.truth.natural_frequencies_hz[0], case.truth.natural_frequencies_hz[1:]
    pair_zeta = case.truth.damping_ratios[1:]

    default = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind)
    np.testing.assert_allclose(default.frequencies_hz, [beam_hz], rtol=GOAL["frequency_rtol"])
    at_pair = [c for c in default.candidates if abs(c.frequency_hz - pair_hz.mean()) < 2 * np.ptp(pair_hz)]
    assert at_pair and all(f"below min_mpc = {MIN_MPC:g}" in " ".join(c.reasons) for c in at_pair), \
        [(c.frequency_hz, c.reasons) for c in default.candidates]
    assert all(COMPLEX_MODES_MIN_MPC < c.quality.mpc < MIN_MPC for c in at_pair), [c.quality.mpc for c in at_pair]  # 0.44

    lowered = extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind,
                            confirmation=ConfirmationCriteria(min_mpc=COMPLEX_MODES_MIN_MPC))
    assert lowered.frequencies_hz.shape == (2,), lowered.frequencies_hz
    np.testing.assert_allclose(lowered.frequencies_hz[0], beam_hz, rtol=GOAL["frequency_rtol"])
    pair = lowered.modes[1]
    np.testing.assert_allclose(pair.frequency_hz, pair_hz, rtol=GOAL["frequency_rtol"])  # 517.91 Hz
    np.testing.assert_allclose(pair.damping_ratio, pair_zeta, rtol=GOAL["damping_rtol"])  # 0.52 %
    assert pair.verdict == "accepted" and pair.mpc > COMPLEX_MODES_MIN_MPC, pair.mpc  # 0.74, MPD 18.6 deg
