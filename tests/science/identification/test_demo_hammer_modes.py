"""The demo's hammer records report the truth's modes only (issue 24).

The records are synthesised here as ``ddfs demo`` makes them (its seed, plan and built machine from
revision 1 of the paper preset, :func:`ddfs.services.demo.run_demo`) and their FRFs estimated with
the parameters of the demo's jobs (:func:`ddfs.services.demo.jobs_for`). The truth is the 5-DOF
model that made each record (its ``truth["modes"]``): at Z_g 300 mm, X_g 400 mm it has no mode
between 326.9 and 447.6 Hz, and the z hit there reported one at 346.8 Hz beside 327.2 Hz.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ddfs.jobs.kinds._inputs import response_channels
from ddfs.jobs.kinds.modal_extract import ModalExtractParams
from ddfs.science.identification.hammer import process_hammer_records
from ddfs.science.identification.modal_extract import extract_modes
from ddfs.science.identification.mode_confirmation import AMONG_MODES_NOTE, ConfirmationCriteria
from ddfs.science.rig import RigParameters
from ddfs.science.virtual_bench import CampaignPlan, campaign
from ddfs.science.virtual_bench.built_machine import built_machine
from ddfs.services.demo import DEMO_SEED, jobs_for
from ddfs.services.rigs import preset_parameters
from tests.science.identification import identification_cases as cases
from tests.science.identification.test_mode_selection import PERTURBATION
from tests.tolerances import (IDENT_DAMPING_RTOL, IDENT_FREQUENCY_RTOL, SELECTION_PERTURBED_DAMPING_RTOL,
                              SELECTION_PERTURBED_FREQUENCY_RTOL, SELECTION_REJECTED_MARGIN)

#: The demo's 18th record: the z hit at Z_g 300 mm, X_g 400 mm (hammer records come first, y then z per configuration).
RECORD = "hammer_c1z_zg300_xg400"


@pytest.fixture(scope="module")
def record():
    params = RigParameters.from_dict(preset_parameters("paper", computed_dir=None).to_dict())
    truth = built_machine(params)
    records = campaign(truth.built, np.random.default_rng(DEMO_SEED), plan=CampaignPlan.demo(), rig_at=truth.at)
    found = next(r for r in itertools.islice(records, 18) if r.name == RECORD)
    return found


def _extract(record, bump=None):
    """The demo job's FRF estimate (its block length and defaults) and extraction (its band) of the record."""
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
    return extract_modes(f, H, f_min=p.f_min, f_max=min(p.f_max, float(f[-1])), channel_names=est.output_names,
                         window_tau_s=q.exponential_tau_s, coherence=est.multiple_coherence, n_averages=est.n_averages)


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


def test_the_same_modes_under_last_digit_perturbations_of_the_demo_record(record):
    rng = np.random.default_rng(9)
    ex = _extract(record)
    again = _extract(record, bump=lambda shape: 1 + PERTURBATION * (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)))
    assert again.frequencies_hz.shape == ex.frequencies_hz.shape, (ex.frequencies_hz, again.frequencies_hz)
    np.testing.assert_allclose(again.frequencies_hz, ex.frequencies_hz, rtol=SELECTION_PERTURBED_FREQUENCY_RTOL)
    np.testing.assert_allclose(again.damping_ratios, ex.damping_ratios, rtol=SELECTION_PERTURBED_DAMPING_RTOL)
