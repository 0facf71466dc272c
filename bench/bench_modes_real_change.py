"""How the automatic mode selection behaves under real change of its input, not 1e-12 noise (issue 24).

The suite asks for the same modes under perturbations of 1e-12 relative; this asks what a second
measurement of the same structure, or a user who types another band, would see. On the five real
hits (``tests/data/real/impact-hits``) the ``modal_extract`` job path (hammer processing at its
defaults, the band given, every other setting at its default) runs

* on each 4-of-5 subset of the hits (5 runs, band 50-4000 Hz): the same structure, one average less;
* on all five hits with the band's edges moved (40-4100, 100-3900, 60-3950, 45-4050 Hz, besides the
  issue's 50-4000 Hz).

Each run's modes are graded against both truths of the hits (built once on all five hits and the
issue's band: ``identification_cases.pyfrf_hits_case``, the expert's rule, and
``pyfrf_hits_decay_case``, the same modes with the free decays' damping) by the goal for unseen real
sets: 1 % in frequency, 30 % in damping, pairs one-to-one (``identification_cases.pair_modes``).
It prints, per run, the modes found, those paired with no truth mode (spurious), and the figures of
the thin margins the last closing note named (3108.7 Hz: its own peak against ``min_peak_db``, its
coherence; 1518 Hz: damping against the expert's); then, per truth mode, in how many runs it is
found within 1 %/30 % by each truth, and the damping range the runs gave it; then, per 4-hit run,
the near misses of the order-64 diagram (the order the five hits converge at) that have no peak of
their own and hold between half and twice ``min_share`` of the summed FRF: before
``mode_confirmation.awaits_order`` a near miss the data confirm kept the order growing, with a peak
or without (``modal_extract._newly_promising``), and the growth past 64 is where spurious modes
came in; now only one with a peak of its own does. No timing goal: the wall time is printed for scale only.

    python bench/bench_modes_real_change.py        (about a minute: the truths' sdypy-EMA runs, 10 jobs)
"""

from __future__ import annotations

import contextlib
import io
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from host import cpu_model, load_average  # noqa: E402  (bench/host.py, beside this script)

from ddfs.jobs.context import InputDataset, JobContext  # noqa: E402
from ddfs.jobs.kinds import modal_extract as extract_job  # noqa: E402
from ddfs.science.identification.hammer import process_hammer_records  # noqa: E402
from ddfs.science.identification.modal_extract import extract_modes  # noqa: E402
from ddfs.science.identification.mode_confirmation import NEAR_MISS_CONFIRMED, ConfirmationCriteria  # noqa: E402
from tests.science.identification import identification_cases as cases  # noqa: E402
from tests.science.identification.test_real_impact_sets import UNSEEN_GOAL  # noqa: E402

#: The bands tried on all five hits (Hz): the issue's first, then its edges moved.
BANDS_HZ = ((50.0, 4000.0), (40.0, 4100.0), (100.0, 3900.0), (60.0, 3950.0), (45.0, 4050.0))
#: The order the five hits' growth converges at, whose near misses are listed.
CONVERGED_ORDER = 64


def job_modes(records, band) -> tuple[dict, float]:
    """The modal_extract job's result on ``records`` (hammer datasets) with ``band`` given, and its wall time."""
    datasets = [InputDataset(k + 1, "hammer", f"hit {k + 1}", {}, m) for k, m in enumerate(records)]
    params = extract_job.ModalExtractParams(f_min=band[0], f_max=band[1])
    ctx = JobContext(job_id=1, kind="modal_extract", params=params, datasets=datasets, rig=None, rig_id=None, rig_revision=None,
                     report=lambda fraction, message: None)
    t0 = time.perf_counter()
    out = extract_job.run(ctx)
    return out.result, time.perf_counter() - t0


def runs() -> list[tuple[str, tuple, tuple]]:
    """(label, records, band) of every run."""
    records = cases.pyfrf_hit_records()
    out = []
    for left_out in range(len(records)):
        subset = tuple(r for k, r in enumerate(records) if k != left_out)
        out.append((f"hits without #{left_out + 1}, 50-4000 Hz", subset, cases.PYFRF_BAND_HZ))
    for band in BANDS_HZ:
        out.append((f"all 5 hits, {band[0]:g}-{band[1]:g} Hz", records, band))
    return out


def _near(items, f_hz: float, tol_hz: float):
    return [m for m in items if abs(m["frequency_hz"] - f_hz) <= tol_hz]


def _margins(result: dict) -> str:
    """The figures of the thin margins at 3108.7 and 1518 Hz in one run."""
    parts = []
    m3108 = _near(result["modes"], 3108.7, 3.0)
    if m3108:
        q = m3108[0]["quality"]
        parts.append(f"3108.7: peak {q['indicator_peak_db'] if q['indicator_peak_db'] is not None else float('nan'):.2f} dB, "
                     f"coh {q['coherence'] if q['coherence'] is not None else float('nan'):.3f}, "
                     f"{100 * m3108[0]['damping_ratio']:.4f} %")
    else:
        c = _near(result["candidates"], 3108.7, 3.0)
        parts.append("3108.7: not a mode" + (f" (candidate: {c[0]['reasons'][-1][:90]})" if c else ""))
    m1518 = _near(result["modes"], 1518.0, 1.0)
    parts.append(f"1518: {100 * m1518[0]['damping_ratio']:.4f} %" if m1518 else "1518: missing")
    held = [c for c in result["candidates"] if any("close component" in r for r in c["reasons"])]
    parts.append("held " + (", ".join(f"{c['frequency_hz']:.2f}" for c in held) or "none"))
    return "; ".join(parts)


def near_misses(records, band) -> str:
    """The order-64 diagram's near misses without a peak of their own whose share is within a factor 2
    of min_share: frequency, damping, share, and whether the data would confirm them."""
    frf = process_hammer_records(list(records), force_channel="force", response_channels=["acc"]).frf
    ex = extract_modes(frf.frequency_hz, frf.H[:, 0, :], f_min=band[0], f_max=band[1], frf_kind="accelerance",
                       coherence=frf.multiple_coherence, n_averages=frf.n_averages, max_order=CONVERGED_ORDER)
    min_share = ConfirmationCriteria().min_share
    near = [c for c in ex.candidates if c.verdict == "not stable" and c.quality.share is not None
            and (c.quality.indicator_peak_db or 0.0) < ConfirmationCriteria().min_peak_db
            and 0.5 * min_share <= c.quality.share <= 2 * min_share]
    return ", ".join(f"{c.frequency_hz:.1f} Hz {100 * c.damping_ratio:.2f} % share {c.quality.share:.4f}"
                     + (" (the data would confirm it)" if NEAR_MISS_CONFIRMED in c.reasons else "") for c in near) or "none"


def main() -> None:
    print(f"CPU: {cpu_model()}; Python {platform.python_version()}; numpy {np.__version__}; {load_average()}")
    t0 = time.perf_counter()
    with contextlib.redirect_stderr(io.StringIO()):
        expert = cases.pyfrf_hits_case().truth
        decay = cases.pyfrf_hits_decay_case().truth
    print(f"truths (built once, all five hits, 50-4000 Hz): {time.perf_counter() - t0:.1f} s")
    truths = (("expert", expert), ("decay", decay))
    n_true = expert.natural_frequencies_hz.size
    found = {name: np.zeros((0, n_true), dtype=bool) for name, _ in truths}
    zeta_runs = [[] for _ in range(n_true)]
    print("\n| run | modes | expert 1%/30% | decay 1%/30% | not in the truth (Hz) | order, converged | margins | s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, records, band in runs():
        result, seconds = job_modes(records, band)
        f = np.array([m["frequency_hz"] for m in result["modes"]])
        z = np.array([m["damping_ratio"] for m in result["modes"]])
        cells = []
        for name, truth in truths:
            hits = cases.frequency_matches(f, z, truth, **UNSEEN_GOAL)
            found[name] = np.vstack([found[name], hits])
            cells.append(f"{int(hits.sum())}/{hits.size}")
        paired = cases.pair_modes(f, expert.natural_frequencies_hz)
        for r, k in enumerate(paired):
            if k >= 0:
                zeta_runs[r].append(z[k])
        spurious = cases.unpaired_modes(f, expert.natural_frequencies_hz)
        print(f"| {label} | {len(f)} | {cells[0]} | {cells[1]} | {', '.join(f'{v:.1f}' for v in spurious) or '-'} | "
              f"{result['max_order']}, {result['converged']} | {_margins(result)} | {seconds:.2f} |")
    n_runs = found["expert"].shape[0]
    print(f"\nPer truth mode: runs (of {n_runs}) that find it within 1 % / 30 %, and the damping the runs gave it")
    print("\n| mode (Hz) | expert's damping % | found (expert) | decay damping % | found (decay) | runs' damping % (min-max) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for r, fr in enumerate(expert.natural_frequencies_hz):
        zr = zeta_runs[r]
        span = f"{100 * min(zr):.4f}-{100 * max(zr):.4f} ({len(zr)} runs)" if zr else "never paired"
        print(f"| {fr:.1f} | {100 * expert.damping_ratios[r]:.4f} | {int(found['expert'][:, r].sum())}/{n_runs} | "
              f"{100 * decay.damping_ratios[r]:.4f} | {int(found['decay'][:, r].sum())}/{n_runs} | {span} |")
    print(f"\nNear misses of the order-{CONVERGED_ORDER} diagram without a peak, share 0.5-2x min_share "
          f"({ConfirmationCriteria().min_share:g}):\n")
    for label, records, band in runs()[:len(cases.pyfrf_hit_records())]:
        print(f"- {label}: {near_misses(records, band)}")
    print(f"\nwall time {time.perf_counter() - t0:.1f} s; {load_average()}")


if __name__ == "__main__":
    main()
