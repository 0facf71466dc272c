"""The demo's hammer records report the truth's modes only (issue 24).

The records are synthesised here as ``ddfs demo`` makes them (its seed, plan and built machine from
revision 1 of the paper preset, :func:`ddfs.services.demo.run_demo`) and their FRFs estimated with
the parameters of the demo's jobs (:func:`ddfs.services.demo.jobs_for`), then extracted on 20-450 Hz
(:data:`FIXTURE_BAND_HZ`, the demo's band when these figures were measured; one test uses the
demo's own, 20-500 Hz). The truth is the 5-DOF
model that made each record (its ``truth["modes"]``): at Z_g 300 mm, X_g 400 mm it has no mode
between 326.9 and 447.6 Hz, and the z hit there reported one at 346.8 Hz beside 327.2 Hz.
"""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from ddfs.jobs.kinds._inputs import response_channels
from ddfs.jobs.kinds.modal_extract import ModalExtractParams
from ddfs.science.identification.hammer import process_hammer_records
from ddfs.science.identification.modal_extract import extract_modes
from ddfs.science.blas import single_threaded_blas
from ddfs.science.identification.mode_confirmation import (AMONG_MODES_NOTE, FINAL_NOTE, IN_PLACE_NOTE, ConfirmationCriteria, _Data,
                                                           _failures, _judge, _n_modes_kept, confirm_modes)
from ddfs.science.rig import RigParameters
from ddfs.science.virtual_bench import CampaignPlan, campaign
from ddfs.science.virtual_bench.built_machine import built_machine
from ddfs.services.demo import DEMO_SEED, jobs_for
from ddfs.services.rigs import preset_parameters
from tests.science.identification import identification_cases as cases
from tests.science.identification.test_mode_selection import PERTURBATION
from tests.tolerances import (IDENT_DAMPING_RTOL, IDENT_FREQUENCY_RTOL, ROUND_OFF_RTOL, SELECTION_PERTURBED_DAMPING_RTOL,
                              SELECTION_PERTURBED_FREQUENCY_RTOL, SELECTION_REJECTED_MARGIN)

#: The demo's 18th record: the z hit at Z_g 300 mm, X_g 400 mm (hammer records come first, y then z per configuration).
RECORD = "hammer_c1z_zg300_xg400"
#: The band the tests below extract the record on, Hz: the demo's until it was widened to
#: ``demo.MODAL_BAND_HZ`` = 20-500 Hz. At 450 Hz the band ends inside the truth's 447.6 Hz mode, whose flank
#: holds the smooth-flank column at 346.8 Hz these tests are about; pinned here so that they keep testing it.
FIXTURE_BAND_HZ = (20.0, 450.0)


@pytest.fixture(scope="module")
def record():
    params = RigParameters.from_dict(preset_parameters("paper", computed_dir=None).to_dict())
    truth = built_machine(params)
    records = campaign(truth.built, np.random.default_rng(DEMO_SEED), plan=CampaignPlan.demo(), rig_at=truth.at)
    found = next(r for r in itertools.islice(records, 18) if r.name == RECORD)
    return found


def _frfs(record, bump=None):
    """The demo job's FRF estimate of the record (its block length and defaults), its FRF matrix and
    the job's parameters."""
    (_, _), (_, modal) = jobs_for(record.kind, record.meta)
    p = ModalExtractParams.model_validate(modal)
    q = p.frf
    force = (q.inputs or ["force"])[0]
    est = process_hammer_records([record.measurement], force_channel=force, block_length_s=q.block_length_s,
                                 response_channels=q.outputs or response_channels(record.measurement, exclude=[force]),
                                 pre_trigger_s=q.pre_trigger_s, force_window_s=q.force_window_s,
                                 exponential_tau_s=q.exponential_tau_s, double_hit_fraction=q.double_hit_fraction,
                                 estimator=q.estimator).frf
    f = est.frequency_hz
    H = est.H.reshape(-1, f.size) * (1 if bump is None else bump(est.H.reshape(-1, f.size).shape))
    return est, H, p


def _extract(record, bump=None, band_hz=FIXTURE_BAND_HZ):
    """The demo job's FRF estimate and extraction of the record, on ``band_hz`` (the demo job's own:
    ``(p.f_min, p.f_max)`` of :func:`_frfs`)."""
    est, H, p = _frfs(record, bump)
    f = est.frequency_hz
    f_min, f_max = band_hz
    return extract_modes(f, H, f_min=f_min, f_max=min(f_max, float(f[-1])), channel_names=est.output_names,
                         window_tau_s=p.frf.exponential_tau_s, coherence=est.multiple_coherence, n_averages=est.n_averages)


def test_the_z_hit_at_the_raised_far_configuration_reports_the_truths_modes_only(record):
    truth = [m for m in record.truth["modes"] if m["frequency_hz"] > 0]
    truth_hz = np.array([m["frequency_hz"] for m in truth])
    assert not np.any((truth_hz > 330.0) & (truth_hz < 440.0))  # the model has no mode near 347 Hz
    ex = _extract(record)
    assert not cases.unpaired_modes(ex.frequencies_hz, truth_hz), (ex.frequencies_hz, truth_hz)
    pairs = cases.pair_modes(ex.frequencies_hz, truth_hz)
    found = {int(t): int(k) for t, k in enumerate(pairs) if k >= 0}
    # what the z hit excites in the band: the axial-and-torsion and high-order torsion modes
    assert sorted(round(truth_hz[t]) for t in found) == [126, 327], ex.frequencies_hz
    for t, k in found.items():
        assert ex.frequencies_hz[k] == pytest.approx(truth_hz[t], rel=IDENT_FREQUENCY_RTOL)
        assert ex.damping_ratios[k] == pytest.approx(truth[t]["damping_ratio"], rel=IDENT_DAMPING_RTOL)
    # every mode's own quality record passes the tests it was accepted by
    c = ConfirmationCriteria()
    for m in ex.modes:
        q = m.quality
        assert q.contribution >= c.min_contribution, m
        assert q.share >= c.min_share or (q.indicator_peak_db or 0.0) >= c.min_peak_db, m
    # the column on the smooth flank is a candidate with its reasons, failing by a margin
    flank = [cand for cand in ex.candidates if abs(cand.frequency_hz - 346.8) < 1.0 and cand.reasons[0] == AMONG_MODES_NOTE]
    assert len(flank) == 1, [(cand.frequency_hz, cand.reasons) for cand in ex.candidates if 340 < cand.frequency_hz < 355]
    q = flank[0].quality
    assert q.contribution < SELECTION_REJECTED_MARGIN * c.min_contribution
    assert q.share < SELECTION_REJECTED_MARGIN * c.min_share and q.indicator_peak_db is None


def test_on_the_demos_own_band_the_z_hit_reports_the_447_hz_mode_too(record):
    """The demo's band (``demo.MODAL_BAND_HZ``, 20-500 Hz) holds the truth's 447.6 Hz mode, which the
    tests above, on 20-450 Hz, have at their band's edge: the z hit reports it beside 126.1 and 326.9 Hz
    (the demo, AMD EPYC: 126.10, 326.94, 447.55 Hz), each within the goal, and nothing the truth lacks."""
    (_, _), (_, modal) = jobs_for(record.kind, record.meta)
    band = (modal["f_min"], modal["f_max"])
    truth = [m for m in record.truth["modes"] if band[0] < m["frequency_hz"] < band[1]]
    truth_hz = np.array([m["frequency_hz"] for m in truth])
    ex = _extract(record, band_hz=band)
    assert not cases.unpaired_modes(ex.frequencies_hz, truth_hz), (ex.frequencies_hz, truth_hz)
    pairs = cases.pair_modes(ex.frequencies_hz, truth_hz)
    found = {int(t): int(k) for t, k in enumerate(pairs) if k >= 0}
    assert sorted(round(truth_hz[t]) for t in found) == [126, 327, 448], ex.frequencies_hz
    for t, k in found.items():
        assert ex.frequencies_hz[k] == pytest.approx(truth_hz[t], rel=IDENT_FREQUENCY_RTOL)
        assert ex.damping_ratios[k] == pytest.approx(truth[t]["damping_ratio"], rel=IDENT_DAMPING_RTOL)


def test_the_same_modes_under_last_digit_perturbations_of_the_demo_record(record):
    rng = np.random.default_rng(9)
    ex = _extract(record)
    again = _extract(record, bump=lambda shape: 1 + PERTURBATION * (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)))
    assert again.frequencies_hz.shape == ex.frequencies_hz.shape, (ex.frequencies_hz, again.frequencies_hz)
    np.testing.assert_allclose(again.frequencies_hz, ex.frequencies_hz, rtol=SELECTION_PERTURBED_FREQUENCY_RTOL)
    np.testing.assert_allclose(again.damping_ratios, ex.damping_ratios, rtol=SELECTION_PERTURBED_DAMPING_RTOL)


#: Where the split pole of the test below lies above the flank column, in that column's half-power
#: half-widths: where a noise floor breeds them (the suite's split poles lay 0.65-1.4 apart,
#: ``ConfirmationCriteria.merge_half_widths``).
SPLIT_HALF_WIDTHS = 0.8


@pytest.fixture(scope="module")
def extracted(record):
    return _extract(record)


#: Columns of the z hit's final diagram (order 160) that are no mode, each with the first words of
#: why: the flank column at 346.8 Hz passes the tests among the candidates and fails them among the
#: modes; 354.9 Hz (415 lines' worth of noise) fails test 2 among the candidates (3.9 % of the summed
#: FRF, no peak); 412.2 Hz (2.6e3) passes them and test 5 does not locate it.
REJECTED_COLUMNS = {"among the modes": (346.84, AMONG_MODES_NOTE), "by test 2": (354.93, "the summed FRF has no peak"),
                    "by test 5": (412.19, "the data do not locate it")}


@pytest.mark.parametrize("rejected, refine", [("among the modes", True), ("among the modes", False), ("by test 2", True),
                                              ("by test 2", False), ("by test 5", True)],
                         ids=["among the modes, refined", "among the modes, not refined", "by test 2, refined",
                              "by test 2, not refined", "by test 5, refined"])
def test_a_split_pole_of_a_rejected_column_is_judged_in_its_place(record, extracted, rejected, refine):
    """The z hit's diagram with one more column 0.8 half-power half-widths above a column that is no
    mode, a split pole such as a noise floor breeds, is merged into that column, which the tests then
    reject (among the modes, or among the candidates: test 2 or test 5). Before, it stayed "merged"
    into "the stronger resonance at X Hz", a resonance that is no mode, and was never judged (e4fd278
    judged it only in the place of a column the tests among the modes drop); now it takes that
    column's place, is judged beside the modes and rejected with its own reasons (beside 346.8 Hz
    refined: the data do not locate it, 346.3 Hz on the bound; not refined, without test 5: it
    explains 1.25 lines' worth of noise among the modes), the modes are those of the diagram without
    it, and no merged candidate names a rejected column as its stronger resonance. (Beside 412.2 Hz
    the split pole is the stronger: 412.2 Hz is merged into it, and judged in its place.)"""
    column_hz, first_words = REJECTED_COLUMNS[rejected]
    est, H, _ = _frfs(record)
    d = extracted.stabilisation
    flank = next(c for c in d.columns if abs(c.frequency_hz - column_hz) < 0.1)
    split = replace(flank, frequency_hz=flank.frequency_hz * (1 + SPLIT_HALF_WIDTHS * flank.damping_ratio))
    order = sorted(range(len(d.columns) + 1), key=lambda k: (d.columns + (split,))[k].frequency_hz)
    place = {k: order.index(k) for k in order}  # old column index (the split pole's: len(d.columns)) -> new
    diagram = replace(d, columns=tuple((d.columns + (split,))[k] for k in order),
                      selected=tuple(sorted([place[k] for k in d.selected] + [place[len(d.columns)]])),
                      near_misses=tuple(place[k] for k in d.near_misses))
    criteria = ConfirmationCriteria(refine=refine)
    with single_threaded_blas():
        found, without = (confirm_modes(est.frequency_hz, H, g, kind="accelerance", criteria=criteria,
                                        coherence=est.multiple_coherence.reshape(H.shape), n_averages=est.n_averages)
                          for g in (diagram, d))
    # the split pole changes no mode
    np.testing.assert_allclose([m.frequency_hz for m in found.modes], [m.frequency_hz for m in without.modes], rtol=ROUND_OFF_RTOL)
    np.testing.assert_allclose([m.damping_ratio for m in found.modes], [m.damping_ratio for m in without.modes], rtol=ROUND_OFF_RTOL)
    # the stronger of the two (the column, or the split pole beside 412.2 Hz) is rejected as the column was
    # without it, the other in its place, with reasons of its own
    pair = [c for c in found.candidates
            if any(c.frequency_hz == pytest.approx(x.frequency_hz, rel=ROUND_OFF_RTOL) for x in (flank, split))]
    assert len(pair) == 2, [(c.frequency_hz, c.verdict) for c in found.candidates if abs(c.frequency_hz - column_hz) < 8]
    heir = [c for c in pair if c.reasons[0] == IN_PLACE_NOTE]
    assert len(heir) == 1 and all(c.verdict == "rejected" for c in pair), [(c.frequency_hz, c.verdict, c.reasons) for c in pair]
    dropped = next(c for c in pair if c is not heir[0])
    assert dropped.reasons[0].startswith(first_words), dropped.reasons
    assert f"{dropped.frequency_hz:.4g} Hz" in heir[0].reasons[1] and len(heir[0].reasons) > 2, heir[0].reasons
    assert not cases.merged_into_rejected(found.candidates), cases.merged_into_rejected(found.candidates)


def test_n_modes_gives_the_place_of_a_mode_the_final_check_drops_to_the_next(record):
    """n_modes = 2 over the z hit's two modes and the flank column at 346.8 Hz, ranked as the candidates
    rank them (326.9 Hz 1.0e6, 346.8 Hz 1.1e4, 126.1 Hz 4.2e3 lines' worth of noise), the columns' poles
    as they are. The final check among the two strongest drops the flank column (3.3 beside 326.9 Hz);
    126.1 Hz, which passes, takes its place. Before, one mode was reported and 126.1 Hz was called
    "beyond n_modes" ("n_modes = 2 keeps the 2 that explain the most")."""
    est, H, _ = _frfs(record)
    d = _extract(record).stabilisation
    assert d.window_tau_s is None  # the poles as measured are the columns'
    columns = [d.columns[k] for k in d.selected]
    poles = np.array([c.pole for c in columns])
    criteria = ConfirmationCriteria()
    data = _Data.on_band(est.frequency_hz, H, d.f_min_hz, d.f_max_hz, est.multiple_coherence.reshape(H.shape), "accelerance",
                         est.n_averages)
    at = {hz: next(i for i, c in enumerate(columns) if abs(c.frequency_hz - hz) < 0.5) for hz in (126.1, 326.9, 346.8)}
    with single_threaded_blas():
        qualities, residues = _judge(data, poles, columns, np.ones(len(columns), dtype=bool))
        passed = sorted(at.values(), key=lambda r: -qualities[r].contribution)
        assert passed == [at[326.9], at[346.8], at[126.1]]
        assert not any(_failures(qualities[r], criteria) for r in passed)  # all three pass among the candidates
        kept, final_q, out = _n_modes_kept(data, poles, poles, passed, columns, qualities, residues, 2, criteria)
    assert kept == [at[326.9], at[126.1]], [columns[r].frequency_hz for r in kept]
    assert [_failures(q, criteria) for q in final_q] == [[], []]
    # The candidate's frequency is recomputed from its pole: equal to the column's to round-off, not to the last digit
    # (346.8360845963817 against ...816 on one AMD EPYC host).
    assert [(c.verdict, c.reasons[0]) for c in out] == [("rejected", FINAL_NOTE)]
    assert out[0].frequency_hz == pytest.approx(columns[at[346.8]].frequency_hz, rel=ROUND_OFF_RTOL)
