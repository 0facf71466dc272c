"""Peaks of the measured FRFs that the modal model does not explain: where to look again.

After the diagram's selection an expert compares the modal model's synthesis with the measured
FRFs and looks again where a clear, coherent resonance peak is not explained (on the real hits of
``tests/data/real/impact-hits`` the global diagram, grown to order 64, has no column at the
3108.8 Hz peak, 18.4 dB above its surroundings at coherence 0.97; growing the order to 96 finds it
but adds spurious columns elsewhere). A peak is searched again when all of these hold:

1. it is **clear**: a local maximum of the summed FRF ``P(f) = sum_o |H_o|^2``
   (:func:`~.mode_indicators.summed_frf_power`) whose prominence (``scipy.signal.peak_prominences``
   on ``10 log10 P``) reaches :data:`SEARCH_MIN_PROMINENCE_DB`: the expert's rule of the suite's
   real sets (``identification_cases.EXPERT_PEAK_PROMINENCE_DB``);
2. **no accepted mode stands for it**: none lies within ``merge_half_widths`` of its half-power
   half-widths (``max(zeta f, df)``) from the peak, the reach within which the confirmation calls
   two poles one resonance;
3. the **synthesis misses it**: the misfit of the band's LSFD of the modes at the peak line,
   ``sum_o |H_o - fit_o|^2``, is at least :data:`SEARCH_MIN_MISS` of the peak's own power and,
   where the coherence states the noise, :data:`SEARCH_MIN_MISS_NOISE` times the H1 random error
   power there (:func:`~.mode_confirmation.h1_random_error_power`);
4. it is **coherent**, where the coherence says something: its ``|H|^2``-weighted coherence at the
   peak line reaches :data:`SEARCH_MIN_COHERENCE`.

What is found there is then a mode only as any other is: a column stable over orders of a local
stabilisation diagram (:func:`~.lscf.zoom_orders` on :func:`search_window`) that passes the tests
of :mod:`.mode_confirmation` (:func:`~.mode_confirmation.search_unexplained_peaks`).

The figures of the suite (the real hits, band 50-4000 Hz, the model of the 10 modes the diagram
accepts): the 3108 Hz peak misses 8.7 times its own power and 1.4e3 times the random error, at
coherence 0.970; 824 Hz (a decaying component of every hit) 0.74 and 815, coherence 0.995; the side
lobe of 1518 Hz at 1521 Hz (2.9 of that mode's half-widths away) 0.56; the anti-resonance region
3121-3196 Hz, where the band fit stands 10-40 times above the data, has coherence 0.78-0.93 (0.951
at 3121 Hz, 3.6 dB); the peak at 3712 Hz beside the 3669/3690 Hz pair misses 0.06 of its power.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from ddfs.science.identification.local_lsfd import line_spacing
from ddfs.science.identification.lscf import pole_frequency_damping

#: Least prominence of a peak of the summed FRF to be searched, dB (the expert's rule: a peak that
#: stands twice its surroundings in amplitude).
SEARCH_MIN_PROMINENCE_DB = 6.0
#: Least misfit of the modal model at the peak line, as a fraction of the peak's power: the
#: synthesis misses half the peak's amplitude or more (real hits: 0.56-8.7 at the peaks searched,
#: 0.06 and below where the accepted modes explain the peak).
SEARCH_MIN_MISS = 0.25
#: ... and, where the coherence states the noise, this many times the H1 random error power there
#: (real hits: 815-5e3 at the peaks searched).
SEARCH_MIN_MISS_NOISE = 20.0
#: Least coherence at the peak line where it is informative (real hits: 0.970-0.999 at the clear
#: peaks, 0.78-0.93 in the anti-resonance region the band fit does not reproduce).
SEARCH_MIN_COHERENCE = 0.95
#: Half-width of the local diagram's window, in lines at least (a lightly damped mode spans one or
#: two; the window also holds the background either side) ...
SEARCH_WINDOW_LINES = 20
#: ... and in the peak's half-power half-widths (as a mode's window, :mod:`.local_lsfd`).
SEARCH_WINDOW_HALF_WIDTHS = 5.0
#: Highest order of the local diagram (even orders from 2: up to this many poles in the window).
SEARCH_MAX_ORDER = 12


@dataclass(frozen=True)
class Peak:
    """A peak of the summed FRF that the modal model does not explain.

    Attributes
    ----------
    frequency_hz : float
        The peak line, Hz.
    prominence_db : float
        Its prominence on ``10 log10`` of the summed FRF, dB.
    half_width_hz : float
        Its half-power half-width read off the summed FRF (at least one line), Hz.
    miss : float
        The modal model's misfit at the peak line over the peak's power.
    miss_noise : float or None
        The same misfit over the H1 random error power there (None without informative coherence).
    coherence : float or None
        ``|H|^2``-weighted coherence at the peak line (None where it says nothing).
    """

    frequency_hz: float
    prominence_db: float
    half_width_hz: float
    miss: float
    miss_noise: float | None
    coherence: float | None

    def describe(self) -> str:
        parts = [f"{self.prominence_db:.1f} dB", f"the modal model misses {self.miss:.2g} of its power"]
        if self.miss_noise is not None:
            parts.append(f"{self.miss_noise:.3g} times the random error")
        if self.coherence is not None:
            parts.append(f"coherence {self.coherence:.3f}")
        return f"the unexplained peak at {self.frequency_hz:.5g} Hz ({', '.join(parts)})"


def _half_width(power: np.ndarray, k: int, df: float) -> float:
    """Half the width (Hz) over which the summed FRF stays above half the peak's power."""
    half = power[k] / 2
    left = k
    while left > 0 and power[left - 1] >= half:
        left -= 1
    right = k
    while right < power.shape[0] - 1 and power[right + 1] >= half:
        right += 1
    return max(0.5 * (right - left) * df, df)


def unexplained_peaks(frequency_hz: np.ndarray, power: np.ndarray, misfit_power: np.ndarray, poles: np.ndarray, *,
                      explained_half_widths: float, random_error_power: np.ndarray | None = None,
                      coherence: np.ndarray | None = None) -> list[Peak]:
    """The peaks to search again (module docstring), most prominent first.

    Parameters
    ----------
    frequency_hz : numpy.ndarray
        Shape ``(n_f,)``, Hz, the band's lines.
    power : numpy.ndarray
        The summed FRF on them, shape ``(n_f,)``.
    misfit_power : numpy.ndarray
        ``sum_o |H_o - fit_o|^2`` of the modal model, shape ``(n_f,)``.
    poles : numpy.ndarray
        The accepted modes' poles, rad/s, as measured.
    explained_half_widths : float
        A mode this many of its half-power half-widths from a peak, or nearer, explains it.
    random_error_power : numpy.ndarray, optional
        The H1 random error power per line (NaN where unknown), shape ``(n_f,)``.
    coherence : numpy.ndarray, optional
        ``|H|^2``-weighted coherence per line, shape ``(n_f,)``, where it is informative.
    """
    level = 10 * np.log10(np.maximum(power, np.finfo(float).tiny))
    found, _ = scipy.signal.find_peaks(level)
    if not found.size:
        return []
    prominence = scipy.signal.peak_prominences(level, found)[0]
    df = line_spacing(frequency_hz)
    fn, zeta = pole_frequency_damping(np.asarray(poles, dtype=np.complex128))
    reach = explained_half_widths * np.maximum(zeta * fn, df)
    out = []
    for k, prom in zip(found, prominence):
        fk = float(frequency_hz[k])
        if prom < SEARCH_MIN_PROMINENCE_DB or np.any(np.abs(fn - fk) <= reach):
            continue
        miss = float(misfit_power[k] / power[k]) if power[k] > 0 else 0.0
        noise = None if random_error_power is None or not np.isfinite(random_error_power[k]) else float(random_error_power[k])
        miss_noise = None if noise is None else (float(misfit_power[k] / noise) if noise > 0 else float("inf"))
        coh = None if coherence is None else float(coherence[k])
        if miss < SEARCH_MIN_MISS or (miss_noise is not None and miss_noise < SEARCH_MIN_MISS_NOISE):
            continue
        if coh is not None and coh < SEARCH_MIN_COHERENCE:
            continue
        out.append(Peak(fk, float(prom), _half_width(power, int(k), df), miss, miss_noise, coh))
    return sorted(out, key=lambda p: -p.prominence_db)


def search_window(frequency_hz: np.ndarray, peak: Peak) -> tuple[float, float]:
    """The local diagram's window around a peak, Hz: ``max(SEARCH_WINDOW_HALF_WIDTHS`` of its
    half-widths, ``SEARCH_WINDOW_LINES`` lines) either side, inside the band."""
    df = line_spacing(frequency_hz)
    reach = max(SEARCH_WINDOW_HALF_WIDTHS * peak.half_width_hz, SEARCH_WINDOW_LINES * df)
    return max(peak.frequency_hz - reach, float(frequency_hz[0])), min(peak.frequency_hz + reach, float(frequency_hz[-1]))
