"""Peaks the modes do not explain: a local diagram looks again (test 6 of :mod:`.mode_confirmation`).

Once the order growth has ended (:func:`search_unexplained_peaks`): where a clear, coherent peak of
the summed FRF is left unexplained by the modal model (:mod:`.residual_peaks`), a local
stabilisation diagram on a window around it (:func:`~.lscf.zoom_orders`, orders up to
:data:`~.residual_peaks.SEARCH_MAX_ORDER`, the same :class:`~.pole_selection.StabilityCriteria`)
gives its column, which must then pass the tests 1-5 of :mod:`.mode_confirmation` among the
accepted modes, and own the peak it was searched for: an indicator peak of at least
``min_peak_db`` in its half-power band, no other pole nearer (a pole beside the peak explains
another part of the FRF; on the real hits the column at 1520.17 Hz, searched for the close
component beside 1518 Hz at 1521 Hz, holds that peak in its half-power band, one line either side,
0.83 Hz away, but only 2.56 dB high, under ``min_peak_db`` = 3; the 3108.7 Hz mode owns its peak at
3.41 dB, a margin of 0.4 dB). A mode found so says so in its reasons; every peak searched and not
confirmed is a candidate with its reasons, or, without a stable local column, a note. A column that
passes every test but owning its peak (the merge test among them: it is not merged), and that the
data locate, is a term the data hold though it is not reported: a close component beside a mode,
which may be a mode the rule does not report (the real hits' 1520.1 Hz is no leakage side lobe,
which has no time-domain component: the free decay of every hit holds a damped exponential at
1520.11-1520.16 Hz, at 0.54-0.56 of 1518 Hz's amplitude). Its candidate reports its pole refined
beside the modes (1520.13 Hz, 0.0343 %), and the modes whose windows it reaches are refined again
with it in their local model (:data:`HELD_NOTE`), since a one-pole window cannot fit the pair and
trades the mode's damping for the misfit (1518.1 Hz on the real hits: 0.019 % and a window misfit
711 times the H1 random error; the pair refined, 0.0315 % and 3.1 times; the hits' free decays say
0.031 %).

Once the search has added or moved modes, every mode's quality record among the modes as they are
reported must pass the tests 1-3, whoever found it (:func:`~.mode_confirmation._final_modes`): a mode
added changes its neighbours' records, and its own was made beside the others before they moved.

The tests themselves, the modes' refinement and their quality records are those of
:mod:`.mode_confirmation`, which knows nothing of this module (the import goes one way).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np

from ddfs.science.identification.local_lsfd import reaching, window_lines
from ddfs.science.identification.lscf import FrfKind, LscfError, pole_frequency_damping, zoom_order_limit, zoom_orders
from ddfs.science.identification.mode_confirmation import (FINAL_NOTE, NEAR_MISS_CONFIRMED, REFINEMENT_SWEEPS, Candidate,
                                                           Confirmation, ConfirmationCriteria, ModeQuality, _accepted_modes,
                                                           _by_frequency, _candidate, _Data, _failures, _final_modes, _located,
                                                           _merge_into, _quality, _unlocated, weighted_coherence)
from ddfs.science.identification.mode_indicators import summed_frf_power
from ddfs.science.identification.pole_selection import (Column, StabilisationDiagram, StabilityCriteria, hz_list,
                                                        stabilisation_diagram)
from ddfs.science.identification.residual_peaks import (SEARCH_MAX_ORDER, Peak, difference_noise_power, difference_residuals,
                                                        search_window, unexplained_peaks, within_reach)

#: Says how a mode found by :func:`search_unexplained_peaks` was found (its reasons' first words).
SEARCH_NOTE = "found by the peak search"
#: The unexplained peaks without a local column that the note names one by one (the others are counted).
SEARCH_NOTE_PEAKS = 3


def _local_column(data: _Data, peak: Peak, criteria: StabilityCriteria, reach_half_widths: float) -> tuple[Column | None, str]:
    """The stable column of the local diagram around ``peak`` nearest to it, within ``reach_half_widths``
    half-power half-widths (its own or the peak's, the wider) of the peak, or None and why."""
    lo, hi = search_window(data.f, peak)
    lines = int(np.count_nonzero((data.f >= lo) & (data.f <= hi)))
    top = min(SEARCH_MAX_ORDER, zoom_order_limit(lines))
    if top < 2:
        return None, f"its window {lo:.5g}-{hi:.5g} Hz holds {lines} lines, too few for a local diagram"
    try:
        orders = zoom_orders(data.f, data.H, f_min=lo, f_max=hi, max_order=top)
    except LscfError as e:  # a window its normal equations do not determine: a note, not a failed extraction
        return None, f"no local diagram on {lo:.5g}-{hi:.5g} Hz: {e}"
    local = stabilisation_diagram(orders, criteria=criteria, f_min=lo, f_max=hi)
    if not local.selected:
        return None, f"its local diagram on {lo:.5g}-{hi:.5g} Hz (orders 2-{top}) has no stable column"
    k = min(local.selected, key=lambda k: abs(local.columns[k].frequency_hz - peak.frequency_hz))
    column = local.columns[k]
    half = max(column.damping_ratio * column.frequency_hz, peak.half_width_hz, data.df)
    if abs(column.frequency_hz - peak.frequency_hz) > reach_half_widths * half:
        return None, (f"the stable column of its local diagram on {lo:.5g}-{hi:.5g} Hz (orders 2-{top}) nearest to it, at "
                      f"{column.frequency_hz:.5g} Hz, lies {abs(column.frequency_hz - peak.frequency_hz) / half:.2g} half-power "
                      f"half-widths away (merge_half_widths = {reach_half_widths:g})")
    return column, ""


def _owns(q: ModeQuality, peak: Peak, criteria: ConfirmationCriteria) -> str:
    """'' when the candidate owns the peak it was searched for, else why not."""
    if q.indicator_peak_db is not None and q.indicator_peak_db >= criteria.min_peak_db and q.indicator_peak_hz == peak.frequency_hz:
        return ""
    held = ("no peak of its own in its half-power band" if q.indicator_peak_db is None
            else f"a peak of {q.indicator_peak_db:.2g} dB at {q.indicator_peak_hz:.5g} Hz in its half-power band")
    return (f"it does not own the peak it was searched for: {held} (min_peak_db = {criteria.min_peak_db:g} at "
            f"{peak.frequency_hz:.5g} Hz)")


#: Said of a searched column that passes every test but owning its peak (the merge test among them),
#: which the data locate: a close component beside a mode (not a leakage side lobe: the real hits'
#: 1520.1 Hz is a damped exponential of every hit's free decay), which may be a mode the rule does not
#: report. The data hold its term, so the modes whose windows it reaches are refined again with it in
#: their local model (:func:`_refined_beside`).
HELD_NOTE = ("a close component the data hold, which may be a mode this rule does not report: held in the local model of "
             "the modes whose windows it reaches, whose poles were refined again with it")


#: Sweeps of :func:`_refined_beside`: each refines the held poles with the modes in their local
#: model, then the modes with the held poles in theirs (the pair's joint fit, one pole at a time).
BESIDE_SWEEPS = 3


def _refined_beside(data: _Data, poles: np.ndarray, held: np.ndarray, max_damping: float) -> tuple[list[int], np.ndarray]:
    """The modes (``poles``, as measured, changed in place) whose window a ``held`` pole reaches,
    refined again with the held poles in their local model (:func:`~.mode_confirmation._located`), each held pole
    refined in turn with the modes in its own (:data:`BESIDE_SWEEPS` times); returns the modes that
    moved and the held poles refined (as measured), which their candidates report. A held pole's
    start is its local column's pole, a median over a few orders, which the last digits of the data moved (1520.17 Hz 0.0368 % against 1520.18 Hz 0.0385 % under a 1e-12
    perturbation): refined, it is the window's best fit, as the mode's is.

    A term the local model lacks pulls the mode's pole towards what fits the rest: on the real five
    hits the close component at 1520.1 Hz, 2 Hz from the mode at 1518.1 Hz, left a one-pole window misfit
    711 times the H1 random error there, with the damping at 0.019 % (the hits' free decays: 0.031 %);
    the pair refined, 3.1 times, and 0.0315 %."""
    held = held.copy()
    n = poles.shape[0]
    near = [r for r in range(n) if np.any(reaching(data.f[window_lines(data.f, *(float(v[0]) for v in pole_frequency_damping(poles[r : r + 1])))],
                                                   held))]
    use = np.ones(n, dtype=bool)
    everyone = np.ones(n + held.shape[0], dtype=bool)
    moved = set()
    for _ in range(BESIDE_SWEEPS):
        for j in range(held.shape[0]):
            refined = _located(data, np.concatenate([poles, held]), n + j, everyone, max_damping)
            if refined.refined:
                held[j] = refined.pole
        for r in near:
            refined = _located(data, poles, r, use, max_damping, modes=True, held=held)
            if refined.refined:
                poles[r] = refined.pole
                moved.add(r)
    return sorted(moved), held


def search_unexplained_peaks(frequency_hz: np.ndarray, frf: np.ndarray, diagram: StabilisationDiagram, found: Confirmation, *,
                             kind: FrfKind, criteria: ConfirmationCriteria, coherence: np.ndarray | None = None,
                             n_averages: int | None = None, n_modes: int | None = None) -> Confirmation:
    """``found`` with the modes a local diagram finds at peaks its modal model does not explain
    (module docstring); the same when there are none. The arguments are those of
    :func:`~.mode_confirmation.confirm_modes` and its result; poles picked by the user are left as
    they are, and no mode is added past ``n_modes`` (the peaks left are named in the notes)."""
    if diagram.picked is not None or not criteria.search_peaks:
        return found
    shift = 1.0 / diagram.window_tau_s if diagram.window_tau_s is not None else 0.0
    data = _Data.on_band(frequency_hz, frf, diagram.f_min_hz, diagram.f_max_hz, coherence, kind, n_averages)
    # Without a mode the model is 0: every clear peak is unexplained (a diagram of too low an order).
    synthesis = np.zeros_like(data.H) if found.fit is None else found.fit.reconstruction
    if synthesis.shape != data.H.shape:  # the band fit leaves out 0 Hz only, which the data do too
        return found
    coh = None if data.coherence is None else weighted_coherence(data.coherence, data.H, axis=0)
    peaks = unexplained_peaks(data.f, data.power, np.sum(np.abs(data.H - synthesis) ** 2, axis=0),
                              found.poles() - shift, explained_half_widths=criteria.merge_half_widths,
                              synthesis_power=summed_frf_power(synthesis),
                              random_error_power=data.random_error_power_per_frf,
                              data_noise_power=difference_noise_power(data.H, per_frf=True),
                              noise_residuals=difference_residuals(data.H),
                              coherence=coh)
    if not peaks:
        return found
    poles = found.poles() - shift
    columns: list[Column | None] = [diagram.column_of(m.pole) for m in found.modes]
    strength = [m.quality.contribution or 0.0 for m in found.modes]
    residues = [m.residue for m in found.modes]
    added: dict[int, str] = {}  # index in ``poles`` -> how it was found
    held: list[complex] = []  # columns the data hold that are not modes (HELD_NOTE)
    held_at: list[int] = []  # their candidates' places in ``out``
    out, notes, bare = list(found.candidates), list(found.notes), []
    max_damping = diagram.criteria.max_damping
    for i_peak, peak in enumerate(peaks):
        if n_modes is not None and poles.shape[0] >= n_modes:
            notes.append(f"n_modes = {n_modes} reached: the unexplained peaks at {hz_list([p.frequency_hz for p in peaks[i_peak:]], 5)} "
                         "were not searched")
            break
        if np.any(within_reach(np.concatenate([poles, np.array(held, dtype=np.complex128)]), peak.frequency_hz,
                               half_widths=criteria.merge_half_widths, df=data.df)):
            continue  # a mode found at an earlier peak, or a column held there (HELD_NOTE), explains this one
        column, why_none = _local_column(data, peak, diagram.criteria, criteria.merge_half_widths)
        if column is None:
            bare.append(f"{peak.frequency_hz:.5g} Hz ({peak.prominence_db:.1f} dB: {why_none})")
            continue
        trial = np.concatenate([poles, [column.pole]])
        r = trial.shape[0] - 1
        everyone = np.ones(trial.shape[0], dtype=bool)
        q, residue = _quality(data, trial, everyone, r, column)
        failed = _failures(q, criteria, among_modes_frfs=data.H.shape[0])  # beside the modes only
        owns = _owns(q, peak, criteria)
        if owns:
            failed.append(owns)
        ft, zt = pole_frequency_damping(trial)
        shapes = np.column_stack(residues + [residue])
        qualities = [ModeQuality()] * r + [q]
        failed += [w for i in range(r) if strength[i] >= q.contribution
                   and (w := _merge_into(i, r, ft, zt, shapes, qualities, criteria))]
        if not failed and criteria.refine:
            failed = [w for w in [_unlocated(_located(data, trial, r, everyone, max_damping))] if w]
        searched = f"searched at {peak.describe()}: its column of the local diagram"
        if failed == [owns] and criteria.refine:
            located = _located(data, trial, r, everyone, max_damping)
            if not located.bounded:
                held.append(complex(trial[r]))
                held_at.append(len(out))
                failed.append(HELD_NOTE)
        if failed:
            out.append(replace(_candidate(column.pole + shift, residue, q, "rejected", [searched + " is not confirmed"] + failed),
                               found_by="peak search"))
            continue
        if criteria.refine:
            for _ in range(REFINEMENT_SWEEPS):
                refined = _located(data, trial, r, everyone, max_damping, modes=True)
                if refined.refined:
                    trial[r] = refined.pole
        poles = trial
        columns.append(column)
        strength.append(q.contribution)
        residues.append(residue)
        added[r] = (f"{SEARCH_NOTE}: {peak.describe()}; its column of the local diagram is stable at "
                    f"{column.n_orders} of {column.span_orders} orders")
    if bare:
        more = f"; and {len(bare) - SEARCH_NOTE_PEAKS} more" if len(bare) > SEARCH_NOTE_PEAKS else ""
        notes.append(f"the peak search found no column at {len(bare)} unexplained peak(s): " + "; ".join(bare[:SEARCH_NOTE_PEAKS]) + more)
    moved, refined_held = (_refined_beside(data, poles, np.array(held, dtype=np.complex128), max_damping) if held
                           else ([], np.zeros(0, complex)))
    # A held candidate reports its refined pole, the window's best fit beside the modes: its column's
    # pole, a median over a few orders, follows the data's last digits (1520.17 Hz 0.0368 % against
    # 1520.18 Hz 0.0385 % under a 1e-12 perturbation). Its quality record is its column's.
    for i, pole in zip(held_at, refined_held):
        fn, zeta = pole_frequency_damping(np.array([pole + shift]))
        out[i] = replace(out[i], frequency_hz=float(fn[0]), damping_ratio=float(zeta[0]), pole=complex(pole + shift))
    if not added and not moved:
        return replace(found, candidates=tuple(sorted(out, key=lambda c: c.frequency_hz)), notes=tuple(notes))
    poles, added, final_q, failed = _checked(data, poles, columns, added, criteria, shift)
    out += failed
    if not poles.size:
        return Confirmation((), tuple(sorted(out, key=lambda c: c.frequency_hz)), None, tuple(notes), found.promising)
    modes, fit = _accepted_modes(data, diagram, poles, shift, final_q)
    # The modes come in order of natural frequency; an added one is known by its index, not by its
    # pole, which _refined_beside may have moved.
    modes = tuple(replace(m, reasons=(added[int(k)],), found_by="peak search") if int(k) in added else m
                  for m, k in zip(modes, _by_frequency(poles)))
    # The band's near misses these modes stand for are the same resonances: not "pick it" as well.
    new_modes = [m for m in modes if m.found_by == "peak search"]
    out = [_stood_for(c, new_modes, shift, criteria.merge_half_widths, data.df) for c in out]
    promising = tuple(f for f in found.promising
                      if not any(_stands_for(m, f, shift, criteria.merge_half_widths, data.df) for m in new_modes))
    return Confirmation(modes, tuple(sorted(out, key=lambda c: c.frequency_hz)), fit, tuple(notes), promising)


def _checked(data: _Data, poles: np.ndarray, columns: list[Column | None], added: dict[int, str], criteria: ConfirmationCriteria,
             shift: float) -> tuple[np.ndarray, dict[int, str], list[ModeQuality], list[Candidate]]:
    """The modes (as measured) whose final quality record passes the tests, whoever found them
    (:func:`~.mode_confirmation._final_modes`): the modes this search added or moved change their
    neighbours' records, and their own were made beside others. Returns them, the search's own among
    them (``added``, renumbered), their records and the others as candidates with their reasons."""
    keep, final_q, failed = _final_modes(data, poles, columns, criteria)
    out = [replace(_candidate(poles[k] + shift, residue, q, "rejected", [FINAL_NOTE] + why + ([added[k]] if k in added else [])),
                   found_by="peak search" if k in added else "diagram") for k, (q, residue, why) in failed.items()]
    return poles[keep], {i: added[k] for i, k in enumerate(keep) if k in added}, final_q, out


def _stands_for(mode: Candidate, frequency_hz: float, shift: float, half_widths: float, df: float) -> bool:
    """``mode`` (its pole as measured) is within reach of a resonance at ``frequency_hz``."""
    return bool(within_reach(np.array([mode.pole - shift]), frequency_hz, half_widths=half_widths, df=df)[0])


def _stood_for(c: Candidate, new_modes: Sequence[Candidate], shift: float, half_widths: float, df: float) -> Candidate:
    """A near miss of the band's diagram that a mode of the peak search stands for no longer says
    "pick it" (nor counts as promising): it names that mode instead."""
    if c.verdict != "not stable" or c.found_by != "diagram":
        return c
    by = next((m for m in new_modes if _stands_for(m, c.frequency_hz, shift, half_widths, df)), None)
    if by is None:
        return c
    return replace(c, reasons=tuple(r for r in c.reasons if r != NEAR_MISS_CONFIRMED) + (
        f"the peak search found the mode at {by.frequency_hz:.5g} Hz within merge_half_widths = {half_widths:g} of it: "
        "the same resonance",))
