"""Issue 24's goal on a real set held out from every threshold of the selection: ten measured accelerance
TFs of a ruler (Jim Woodhouse's, from torebutlin/pydvma; ``tests/data/real/ruler-tf``), band 20-2000 Hz
given and nothing else.

The authors publish no modes of it, so the truth is the expert's rule of
``identification_cases.expert_modes``, unchanged (the file has no coherence). Band and truth were fixed
before the product was first run on the set: where the product misses the goal, that is the finding,
stated as a strict xfail with the measured figures beside a plain test at the measured level (it fails if
the product gets worse; raise it when the product gets better).

**No longer unseen for the shape test.** ``mode_confirmation.MIN_MPC`` (a mode's residues near-real among
the modes, from 3 FRFs) was added after the ruler's figures had been seen: the hold-out report quoted the
MPC of its reported modes. The floor (0.5) comes from a principle (a noise pole's expected MPC, ``2 / (n + 1)``)
and its margins on the other cases (their true modes 0.91 and more), not from the ruler; but the ruler's
figures since then (22 modes, 16 outside the truth, before; 12 and 6 after) are no unseen-set figures for it.

The rule rejects two strong peaks of the ruler's bending series, 39.7 Hz (25 dB) and 211.8 Hz (21 dB):
its window (the sdypy-EMA pole within 0.3 % of the peak line) is 0.12 and 0.64 Hz wide there, 0.2 and 1.0
line at 0.61 Hz lines, and sdypy-EMA's pole sits 0.25 and 0.85 Hz off the peak line. The product reports a
mode at both; the grading counts them as outside the truth, as it counts every other unpaired mode."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from ddfs.jobs.context import InputDataset, JobContext
from ddfs.jobs.kinds import modal_extract as extract_job
from ddfs.science.identification.modal_extract import extract_modes
from ddfs.science.measurement import Measurement
from tests.science.identification import identification_cases as cases
from tests.science.identification.test_mode_selection import _spurious
from tests.science.identification.test_real_impact_sets import UNSEEN_GOAL
from tests.tolerances import IDENT_FOUND_FRACTION_MIN, IDENT_FREQUENCY_RTOL_DAMPED, IDENT_SPURIOUS_FRACTION_MAX

#: The product's level on the ruler as measured (AMD EPYC; 12 modes since the shape test, 22 before it):
#: true modes found within 1 %/30 % (of 7) ...
RULER_FOUND_MEASURED = 5
#: ... and reported modes paired with no true mode (of 12; 16 of 22 before the shape test).
RULER_OUTSIDE_TRUTH_MEASURED = 6


@functools.lru_cache(maxsize=1)
def _extract():
    case = cases.ruler_case()
    return extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind)


def _graded(ex, case):
    hits = cases.frequency_matches(ex.frequencies_hz, ex.damping_ratios, case.truth, **UNSEEN_GOAL)
    return hits, _spurious(ex.frequencies_hz, case.truth.natural_frequencies_hz)


def test_the_ruler_file_is_ten_accelerances_on_the_loggers_axis():
    f, H = cases.ruler_frfs()
    assert H.shape == (10, 16385) and np.iscomplexobj(H)
    np.testing.assert_allclose(np.diff(f), 20000.0 / 32768)  # 0.6104 Hz lines up to 10 kHz
    assert f[-1] == 10000.0
    np.testing.assert_array_equal(H[:, 0], H[:, 1])  # the logger copies the first line into the DC row


def test_the_expert_truth_of_the_ruler():
    """The rule keeps 7 modes in 20-2000 Hz (damping 0.13-1.49 %); pinned so that a change of the rule or
    of sdypy-EMA shows. Rejected: 39.7 and 211.8 Hz (the module docstring) and 1398.9 Hz (9 dB, no pole
    of sdypy-EMA held near it)."""
    truth = cases.ruler_case().truth
    np.testing.assert_allclose(truth.natural_frequencies_hz, [108.63, 352.32, 517.54, 551.13, 729.58, 968.86, 1721.33],
                               rtol=IDENT_FREQUENCY_RTOL_DAMPED / 10)


@pytest.mark.xfail(strict=True, reason=(
    "measured (AMD EPYC): 5 of the 7 expert modes (71 %) within 1 %/30 %, against the goal's 90 %; 6 of the 12 reported "
    "modes outside the truth, against the goal's 1 in 10. Missed: 968.86 Hz (reported at 965.9 Hz, 2.15 % against 1.38 %) and "
    "1721.33 Hz (a stable column at 1708.7 Hz the data do not locate; 1759.3 Hz reported, 2.2 % away). Outside the truth: 39.4 "
    "and 212.1 Hz (peaks the rule's window rejects), 826.0, 1113.7, 1394.1 and 1759.3 Hz (band-fit MPC 0.92, 0.34, 0.75 and "
    "0.15). The growth ends at order 64 since a near miss without a peak no longer keeps it going "
    "(mode_confirmation.awaits_order); before, it was still changing at 160, with 269.98, 825.6 and 1386.1 Hz outside the truth "
    "in place of 826.0, 1394.1 and 1759.3 Hz, and the same counts. The shape test (MIN_MPC) was written after these figures "
    "were first seen: the module docstring"))
def test_the_ruler_reaches_the_unseen_set_goal():
    case, ex = cases.ruler_case(), _extract()
    hits, spurious = _graded(ex, case)
    assert len(spurious) <= IDENT_SPURIOUS_FRACTION_MAX * len(ex.modes), spurious
    assert hits.mean() >= IDENT_FOUND_FRACTION_MIN, (hits.sum(), hits.size, ex.frequencies_hz)


def test_the_ruler_at_the_measured_level():
    """Not the goal: the level measured on the hold-out, so that a change that makes it worse fails."""
    case, ex = cases.ruler_case(), _extract()
    hits, spurious = _graded(ex, case)
    assert hits.sum() >= RULER_FOUND_MEASURED, (hits, ex.frequencies_hz, ex.damping_ratios)
    assert len(spurious) <= RULER_OUTSIDE_TRUTH_MEASURED, spurious


def test_the_modal_extract_job_on_the_ruler_gives_the_science_modes():
    """The real job path: the ten TFs as one in-memory ``frf`` dataset (accelerance), the band given,
    every other setting at its default."""
    case = cases.ruler_case()
    arrays = {"frequency": case.frequency_hz}
    for k, h in enumerate(case.H):
        arrays[f"p{k}_re"], arrays[f"p{k}_im"] = h.real, h.imag
    ds = InputDataset(1, "frf", "ruler", {"quantity": "accelerance"}, Measurement.from_arrays(arrays))
    params = extract_job.ModalExtractParams(f_min=case.f_min, f_max=case.f_max)
    ctx = JobContext(job_id=1, kind="modal_extract", params=params, datasets=[ds], rig=None, rig_id=None, rig_revision=None,
                     report=lambda fraction, message: None)
    out = extract_job.run(ctx)
    assert out.result["frf_kind"] == "accelerance"
    np.testing.assert_allclose([m["frequency_hz"] for m in out.result["modes"]], _extract().frequencies_hz,
                               rtol=IDENT_FREQUENCY_RTOL_DAMPED / 100)
