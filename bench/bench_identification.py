"""Identification accuracy on the issue-12 cases (figures, not timings): run it on main before a
change and on the branch after, and compare.

For each FRF case only the band is given, as a user would (every other setting at its default):
the share of true modes reported within 0.5 % in frequency (1 % above 3 % damping) and 30 % in
damping, and whether an empty result came with a reason. For the impact records: whether the
defaults process the hit at all, and the largest relative difference, over the band where the
force spectrum is within 40 dB of its peak, between the hammer H1 and a plain ``conj(F) Y / |F|^2``
of the same samples (less the true force offset where the record has one). The last record has a
2 ms pulse, a 0.8 N offset and settings tuned so that main accepts it: main's pre-trigger mean
took in the pulse's rising edge.

The real beam FRFs (``tests/data/real/beam-frf``) have no printed truth; the reference is the
expert's reading of their diagram: the poles nearest the six resonance peaks at order 60.

    python bench/bench_identification.py
"""

from __future__ import annotations

import inspect
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from ddfs.science.identification import hammer, lscf, modal_extract  # noqa: E402
from ddfs.science.synthesis import ModalModel  # noqa: E402
from tests.science.identification import identification_cases as cases  # noqa: E402
from tests.real_data import real_file  # noqa: E402
from tests.tolerances import (  # noqa: E402
    IDENT_DAMPED_ABOVE,
    IDENT_DAMPING_RTOL,
    IDENT_FREQUENCY_RTOL,
    IDENT_FREQUENCY_RTOL_DAMPED,
)

BEAM_PEAKS_HZ = [52, 142, 279, 460, 687, 959]  # where the beam's magnitude peaks are (README's rounded values)
FORCE_BAND_DB = 40.0


def _beam_case() -> cases.FrfCase:
    H = np.array([[complex(v) for v in real_file(f"beam-frf/meas_point_{i}.txt").read_text().split()] for i in (1, 2, 3)])
    f = np.arange(H.shape[1], dtype=float)
    # The expert's reading: at order 60 (a clean diagram), the pole closest to each peak.
    orders = lscf.lscf_orders(f, H, f_min=20, f_max=1000, max_order=60)
    poles = orders[-1][1]
    fn, zeta = lscf.pole_frequency_damping(poles)
    pick = [int(np.argmin(np.abs(fn - p))) for p in BEAM_PEAKS_HZ]
    truth = ModalModel(fn[pick], zeta[pick], np.zeros((3, len(pick))))
    return cases.FrfCase("real beam FRFs (3 points, accelerance)", f, H, "accelerance", 20.0, 1000.0, truth)


def _frf_row(case: cases.FrfCase) -> tuple[int, int, bool]:
    t0 = time.perf_counter()
    ex = modal_extract.extract_modes(case.frequency_hz, case.H, f_min=case.f_min, f_max=case.f_max, frf_kind=case.kind)
    elapsed = time.perf_counter() - t0
    hits = cases.frequency_matches(ex.frequencies_hz, ex.damping_ratios, case.truth, frequency_rtol=IDENT_FREQUENCY_RTOL,
                                   frequency_rtol_damped=IDENT_FREQUENCY_RTOL_DAMPED, damped_above=IDENT_DAMPED_ABOVE,
                                   damping_rtol=IDENT_DAMPING_RTOL)
    warnings = list(getattr(ex, "warnings", ()))
    silent = len(ex.modes) == 0 and not warnings
    found = ", ".join(f"{m.frequency_hz:.1f} Hz/{m.damping_ratio * 100:.2f} %" for m in ex.modes) or "none"
    print(f"- {case.name}: {hits.sum()}/{hits.size} true modes within tolerance; {len(ex.modes)} reported ({found}); "
          f"{elapsed:.2f} s")
    if warnings:
        for w in warnings:
            print(f"    warning: {w}")
    if silent:
        print("    EMPTY RESULT WITHOUT A REASON")
    return int(hits.sum()), int(hits.size), silent


def _impact_row(case: cases.ImpactCase, force_offset_n: float = 0.0, **kwargs) -> tuple[bool, float]:
    rec = case.record
    if "block_length_s" not in kwargs and \
            inspect.signature(hammer.process_hammer_records).parameters["block_length_s"].default is inspect.Parameter.empty:
        kwargs["block_length_s"] = 1.0  # the job's default on main
    try:
        res = hammer.process_hammer_records([rec.to_measurement()], force_channel="force",
                                            response_channels=list(rec.response_names), **kwargs)
    except hammer.HammerError as exc:
        print(f"- {case.name}: refused with the defaults: {exc}")
        return False, float("nan")
    # The plain H1 of the very same samples: the block the processing used, nothing removed.
    n = int(round(res.block_length_s * rec.sample_rate_hz))
    hit = res.hits[0]
    pre = getattr(hit, "pre_trigger_s", res.pre_trigger_s)  # main has no per-hit pre-trigger
    first = int(round(hit.trigger_time_s * rec.sample_rate_hz)) - int(round(pre * rec.sample_rate_hz))
    first = max(first, 0)
    ref = cases.plain_h1(rec.force_n[first:first + n] - force_offset_n, rec.responses[:, first:first + n])
    ours = res.frf.H[:, 0, :]
    F = np.abs(np.fft.rfft(rec.force_n[first:first + n]))
    f = np.fft.rfftfreq(n, 1 / rec.sample_rate_hz)
    band = (F > F.max() * 10 ** (-FORCE_BAND_DB / 20)) & (f >= case.f_min) & (f <= case.f_max)
    rel = np.abs(ours[:, band] - ref[:, band]) / np.abs(ref[:, band])
    err = float(np.max(rel))
    print(f"- {case.name}: processed ({res.n_accepted} hit), block {res.block_length_s:.4f} s, "
          f"|H1 - plain H1| / |plain H1| max {err:.2e}, median {np.median(rel):.2e} over {case.f_min:g}-{case.f_max:g} Hz")
    return True, err


def main() -> None:
    rng = np.random.default_rng(12)
    print("Modal extraction with only the band given")
    total = found = silent = 0
    for case in (cases.roving_hammer_frfs(rng), cases.wide_band_frfs(rng), _beam_case(),
                 cases.heavily_damped_frf(rng), cases.out_of_band_frf(rng)):
        k, n, s = _frf_row(case)
        found, total, silent = found + k, total + n, silent + s
    print(f"  modes within tolerance: {found}/{total} = {found / total * 100:.0f} % (goal >= 90 %); "
          f"silent empty results: {silent} (goal 0)")
    print("Impact records with the default settings")
    for case in (cases.early_impact_record(np.random.default_rng(1), sample_rate_hz=51_200.0, hit_sample=10),
                 cases.early_impact_record(np.random.default_rng(2), sample_rate_hz=20_000.0, hit_sample=3),
                 cases.early_impact_record(np.random.default_rng(3), sample_rate_hz=51_200.0, hit_sample=60),
                 cases.early_impact_record(np.random.default_rng(4), sample_rate_hz=51_200.0, hit_sample=10, force_windowed=True)):
        _impact_row(case)
    print("Impact record with the settings tuned so that main accepts it (block 0.99 s, pre-trigger 0.8 ms):")
    case = cases.early_impact_record(np.random.default_rng(3), hit_sample=40, force_offset_n=0.8, pulse_duration_s=2e-3)
    _impact_row(case, block_length_s=0.99, pre_trigger_s=0.0008, force_offset_n=0.8)
    print(f"  goal: processed with the defaults, H1 = plain H1 to {1e-3:g} on a clean force record")


if __name__ == "__main__":
    main()
