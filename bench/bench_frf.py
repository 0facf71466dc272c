"""Benchmark (issue 4): FRF estimation of 1 input and 12 outputs, 60 s at 10 kHz.

Ours: :func:`ddfs.science.identification.frf_estimate.estimate_frf` (one FFT per channel per
segment, all spectra from those). Baseline: ``scipy.signal.welch`` of the input, then per output
``scipy.signal.csd`` (input, output) and ``scipy.signal.welch`` (output), H1 = Gxy / Gxx and
coherence = |Gxy|^2 / (Gxx Gyy). Same numbers to 1e-10 relative; goal: at least 2.5x faster.

Run: ``python bench/bench_frf.py``
"""

from __future__ import annotations

import time

import numpy as np
import scipy.signal

from ddfs.science.identification.frf_estimate import estimate_frf

FS = 10_000.0
DURATION_S = 60.0
N_OUT = 12
WELCH = {"window": "hann", "nperseg": 4096, "noverlap": 2048}
REPEATS = 3
RTOL = 1e-10


def _data(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    n = int(FS * DURATION_S)
    x = rng.standard_normal(n)
    y = np.empty((N_OUT, n))
    for o in range(N_OUT):
        b, a = scipy.signal.butter(2, [50 + 300 * o, 120 + 300 * o], btype="band", fs=FS)
        y[o] = scipy.signal.lfilter(b, a, x) + 0.05 * rng.standard_normal(n)
    return x, y


def _baseline(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    _, gxx = scipy.signal.welch(x, FS, **WELCH)
    h = np.empty((N_OUT, gxx.shape[0]), dtype=complex)
    coh = np.empty((N_OUT, gxx.shape[0]))
    for o in range(N_OUT):
        _, gxy = scipy.signal.csd(x, y[o], FS, **WELCH)
        _, gyy = scipy.signal.welch(y[o], FS, **WELCH)
        h[o] = gxy / gxx
        coh[o] = np.abs(gxy) ** 2 / (gxx * gyy)
    return h, coh


def _best(fn, *args):
    best, out = np.inf, None
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    x, y = _data(np.random.default_rng(0))
    t_ours, est = _best(lambda a, b: estimate_frf(a, b, FS, **WELCH), x, y)
    t_base, (h_ref, coh_ref) = _best(_baseline, x, y)
    dc_free = slice(1, None)  # the DC line is rounding noise after mean removal: no relative error there
    h_err = np.max(np.abs(est.H[:, 0, dc_free] - h_ref[:, dc_free]) / np.abs(h_ref[:, dc_free]))
    coh_err = np.max(np.abs(est.coherence[:, 0, dc_free] - coh_ref[:, dc_free]) / coh_ref[:, dc_free])
    print(f"1 input, {N_OUT} outputs, {DURATION_S:.0f} s at {FS / 1e3:.0f} kHz, nperseg {WELCH['nperseg']}, "
          f"{est.n_averages} averages; best of {REPEATS}")
    print(f"  estimate_frf (ours)           : {t_ours * 1e3:8.1f} ms")
    print(f"  scipy csd + welch per output  : {t_base * 1e3:8.1f} ms")
    print(f"  ratio (baseline / ours)       : {t_base / t_ours:8.2f} x   (goal >= 2.5 x)")
    print(f"  max relative difference H1 {h_err:.2e}, coherence {coh_err:.2e} (required <= {RTOL:g})")
    if not (h_err <= RTOL and coh_err <= RTOL):
        raise SystemExit("numbers differ from scipy beyond 1e-10")


if __name__ == "__main__":
    main()
