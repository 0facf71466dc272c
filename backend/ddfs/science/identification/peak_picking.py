"""Peak picking with half-power damping: the quick look before (or instead of) LSCF.

Peaks are picked on the power sum ``P(f) = sum_o |H_o(f)|^2`` over all FRFs, so a mode that one
sensor misses is still found. Near an isolated, lightly damped mode ``P`` follows the single-mode
curve, whose half-power points ``f_1 < f_n < f_2`` (``P = P_peak / 2``) give
``zeta = (f_2 - f_1) / (2 f_n)``. The peak frequency is refined by a parabola through the log
power of the three bins around the maximum, the half-power points by linear interpolation between
bins. The shape is the complex FRF column at the bin nearest the peak: the residue direction of
an isolated mode (up to a factor common to all FRFs).

Half-power damping is biased high when the half-power band is only a few lines wide, and when
modes overlap; LSCF is the accurate method.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from ddfs.science.errors import InvalidInput


class PeakPickingError(InvalidInput):
    """Invalid arguments for peak picking."""


@dataclass(frozen=True)
class PickedPeak:
    """One peak of the power sum.

    Attributes
    ----------
    frequency_hz : float
    damping_ratio : float
        Half-power estimate; NaN when a half-power point lies outside the band or past a
        neighbouring peak.
    shape : numpy.ndarray
        Complex, shape ``(n_frf,)``: FRFs at the peak bin.
    prominence_db : float
        Prominence of the peak in the power sum, dB.
    """

    frequency_hz: float
    damping_ratio: float
    shape: np.ndarray
    prominence_db: float


def _crossing(f: np.ndarray, p: np.ndarray, i0: int, i1: int, level: float) -> float:
    """Frequency where ``p`` falls to ``level`` walking from bin i0 towards bin i1 (exclusive)."""
    step = 1 if i1 > i0 else -1
    for i in range(i0, i1 - step, step):
        j = i + step
        if p[j] <= level:
            t = (p[i] - level) / (p[i] - p[j])
            return float(f[i] + t * (f[j] - f[i]))
    return float("nan")


def pick_peaks(
    frequency_hz: np.ndarray,
    frf: np.ndarray,
    *,
    f_min: float,
    f_max: float,
    n_modes: int | None = None,
    min_prominence_db: float = 6.0,
) -> list[PickedPeak]:
    """Peaks of the FRF power sum with half-power damping.

    Parameters
    ----------
    frequency_hz : array_like
        Shape ``(n_f,)``, Hz, uniformly spaced.
    frf : array_like
        Complex, shape ``(n_frf, n_f)``.
    f_min, f_max : float
        Band searched, Hz.
    n_modes : int, optional
        Keep the ``n_modes`` most prominent peaks (default: all above ``min_prominence_db``).
    min_prominence_db : float
        Minimum prominence of a peak in ``10 log10 P``, dB.

    Returns
    -------
    list of PickedPeak
        Sorted by frequency.
    """
    f = np.asarray(frequency_hz, dtype=np.float64)
    H = np.asarray(frf, dtype=np.complex128)
    if H.ndim != 2 or H.shape[1] != f.shape[0]:
        raise PeakPickingError(f"frf must be (n_frf, n_f) with n_f = {f.shape[0]}, got {H.shape}")
    if not f_min < f_max:
        raise PeakPickingError(f"need f_min < f_max, got {f_min}, {f_max}")
    if n_modes is not None and n_modes < 1:
        raise PeakPickingError(f"n_modes must be >= 1, got {n_modes}")
    band = np.flatnonzero((f >= f_min) & (f <= f_max) & np.all(np.isfinite(H), axis=0))
    if band.size < 3:
        raise PeakPickingError(f"fewer than 3 FRF lines in [{f_min}, {f_max}] Hz")
    fb, Hb = f[band], H[:, band]
    power = np.sum(np.abs(Hb) ** 2, axis=0)
    log_power = 10 * np.log10(np.maximum(power, np.finfo(float).tiny))
    peaks, props = scipy.signal.find_peaks(log_power, prominence=min_prominence_db)
    order = np.argsort(-props["prominences"])
    if n_modes is not None:
        order = order[:n_modes]
    kept = np.sort(peaks[order])
    prominence = dict(zip(peaks.tolist(), props["prominences"].tolist()))
    result = []
    for n, i in enumerate(kept):
        if 0 < i < fb.shape[0] - 1:
            y0, y1, y2 = log_power[i - 1 : i + 2]
            denom = y0 - 2 * y1 + y2
            offset = 0.5 * (y0 - y2) / denom if denom != 0 else 0.0
            fn = float(fb[i] + offset * (fb[i + 1] - fb[i]))
            peak_power = float(10 ** ((y1 - 0.25 * (y0 - y2) * offset) / 10))
        else:
            fn, peak_power = float(fb[i]), float(power[i])
        left_stop = kept[n - 1] if n > 0 else -1
        right_stop = kept[n + 1] if n + 1 < kept.size else fb.shape[0]
        f1 = _crossing(fb, power, i, left_stop, peak_power / 2)
        f2 = _crossing(fb, power, i, right_stop, peak_power / 2)
        zeta = (f2 - f1) / (2 * fn) if np.isfinite(f1) and np.isfinite(f2) else float("nan")
        result.append(PickedPeak(fn, float(zeta), Hb[:, i].copy(), float(prominence[int(i)])))
    return result
