"""Damping from the free decay of a hammer hit, by a zoom and the matrix pencil: an estimator
independent of any FRF fit, used to build a truth (test side, not product code).

Method, for one mode near ``f0`` of one record:

1. *Zoom.* The response after the hit is a sum of damped exponentials
   ``x(t) = sum_r a_r exp(s_r t) + c.c.``; mixed down by ``exp(-i 2 pi f0 t)`` the mode's term
   becomes ``a_r exp((s_r - i 2 pi f0) t)``, a slow complex exponential with the *same* decay rate.
   The mixed signal is low-passed and decimated in stages (``scipy.signal.decimate``, FIR, zero phase:
   no phase or delay is added, and an exponential that fills the filter's whole support leaves
   it multiplied by a constant, its pole unchanged), from 25.6 kHz to ``fs / prod(stages)``
   (200 Hz by default: the modes within about +-80 Hz of ``f0`` are kept, the others filtered out).
2. *Span.* Only samples whose whole filter support lies inside the record after the hit are
   kept: from the hit (``argmax |force|``) plus the filters' settling time (the sum over stages
   of half a filter's length, ``10 q`` input samples each: 78 ms for 8 x 8 x 2) to the record's
   end minus the same. The pulse itself (0.3 ms) ends well inside the first of these.
3. *Matrix pencil* (Hua & Sarkar 1990, "Matrix pencil method for estimating parameters of
   exponentially damped/undamped sinusoids in noise", IEEE Trans. ASSP 38(5), 814-824; Sarkar &
   Pereira 1995, IEEE Antennas Propag. Mag. 37(1), 48-55): the Hankel matrix ``Y`` of the ``N``
   samples with pencil parameter ``L = N // 3`` (their choice between N/3 and N/2 for the least
   variance) is factored by an SVD, ``Y = U S V^H``; the number of poles ``M`` is the number of
   singular values above ``PENCIL_SV_FLOOR_RATIO`` times their median (most of the ``L + 1`` are
   the noise's, which lie within a factor 2 of their median for this aspect ratio:
   Marchenko-Pastur) and above the largest over ``PENCIL_SV_DYNAMIC_RANGE`` (Hua & Sarkar's
   ``sigma_M / sigma_max ~ 10^-p`` for data good to ``p`` digits: without it a strong mode's
   departures from a pure exponential are fitted by extra poles that split it); the poles ``z_k``
   are the eigenvalues of ``pinv(V1) V2``, ``V1`` and ``V2`` the first ``M`` rows of ``V^H``
   transposed (not conjugated: those rows span ``[1, z_k, ..., z_k^L]``; their conjugates would
   mirror each pole about ``f0``) without their last and first row, and the amplitudes a
   least-squares fit of ``z_k^n``. A pole ``z`` gives ``s = ln(z) fs_d + i 2 pi f0``: the natural
   frequency ``|s| / 2 pi`` and the damping ratio ``zeta = -Re(s) / |s|``.
4. *The mode.* Its components are the physical poles (``0 < zeta < max_damping``) within
   ``window_rtol`` of ``f0`` at least ``CLOSE_COMPONENT_FRACTION`` as strong (amplitude at the
   span's start) as the strongest there; the mode is the one nearest ``f0`` (the truth fixes the
   frequency, the decay the damping: of a pair of comparable strength the strongest changes from
   hit to hit, the nearest does not). When another component lies within
   ``CLOSE_COMPONENT_LINES`` lines of the record's FRF (1 / its duration) the mode is flagged
   ``close``: the FRF sees the two as one peak, one damping does not describe it, and both are
   reported.

The verification against analytic decays (close pair 1 Hz apart, neighbours 15-40 Hz away, the
real records' noise) and the insensitivity to ``M``, the span's start and the decimation are in
``test_free_decay.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import decimate

#: Decimation stages from 25.6 kHz (each ``scipy.signal.decimate`` FIR, zero phase): 200 Hz.
DECAY_STAGES = (8, 8, 2)
#: ``M`` counts the singular values of the Hankel matrix above this multiple of their median (the
#: noise's lie within a factor 2 of it) ...
PENCIL_SV_FLOOR_RATIO = 3.0
#: ... and above the largest one divided by this (Hua & Sarkar's 10^p for data good to p = 2
#: digits as a sum of exponentials: the filters' stopband, -53 dB, and a real structure's
#: departures from linearity bound it).
PENCIL_SV_DYNAMIC_RANGE = 100.0
#: A mode's components are the poles near it at least this fraction of the strongest's amplitude ...
CLOSE_COMPONENT_FRACTION = 0.2
#: ... and two of them within this many lines of the record's FRF (1 / its duration) are a close pair.
CLOSE_COMPONENT_LINES = 2.0


@dataclass(frozen=True)
class DecayPole:
    """One damped exponential of a zoomed decay: natural frequency (Hz), damping ratio, amplitude at
    the span's start (the record's units, half the real cosine's amplitude)."""

    frequency_hz: float
    damping_ratio: float
    amplitude: float


@dataclass(frozen=True)
class DecayFit:
    """The matrix pencil of one zoomed record.

    Attributes
    ----------
    poles : tuple of DecayPole
        Strongest first.
    n_poles : int
        ``M``, the rule's or the caller's.
    singular_values : numpy.ndarray
        Of the Hankel matrix, descending, shape ``(L + 1,)``.
    sample_rate_hz, t_start_s, t_end_s : float
        The zoomed samples' rate and the span fitted, s after the hit.
    """

    poles: tuple[DecayPole, ...]
    n_poles: int
    singular_values: np.ndarray
    sample_rate_hz: float
    t_start_s: float
    t_end_s: float


@dataclass(frozen=True)
class ModeDecay:
    """A mode's free decay: the component read as the mode (step 4 of the module), its damping and
    amplitude, and all the components near ``f0`` (the mode's first, the others strongest first);
    ``close``: another lies within two lines of it."""

    frequency_hz: float
    damping_ratio: float
    amplitude: float
    components: tuple[DecayPole, ...]
    close: bool


def settling_s(sample_rate_hz: float, stages: tuple[int, ...] = DECAY_STAGES) -> float:
    """Half the length of each stage's FIR (``scipy.signal.decimate``'s ``10 q`` input samples), summed, in s."""
    total, rate = 0.0, float(sample_rate_hz)
    for q in stages:
        total += 10 * q / rate
        rate /= q
    return total


def zoom(time_s: np.ndarray, x: np.ndarray, f0_hz: float, *, hit_s: float,
         stages: tuple[int, ...] = DECAY_STAGES, t_start_s: float | None = None,
         t_end_s: float | None = None) -> tuple[np.ndarray, float, float, float]:
    """``x`` mixed down by ``f0_hz`` and decimated, on the span after the hit (step 1-2 of the module).

    Shapes: ``time_s, x (n_t,)``. Returns the complex samples, their rate (Hz) and the span's
    start and end (s after ``hit_s``); the span defaults to the filters' settling time inside
    each end.
    """
    time_s, x = np.asarray(time_s, dtype=float), np.asarray(x, dtype=float)
    if time_s.shape != x.shape or time_s.ndim != 1:
        raise ValueError(f"time_s and x must be one-dimensional and alike, got {time_s.shape} and {x.shape}")
    fs = (time_s.size - 1) / (time_s[-1] - time_s[0])
    settle = settling_s(fs, stages)
    t = time_s - hit_s
    start = settle if t_start_s is None else float(t_start_s)
    end = t[-1] - settle if t_end_s is None else float(t_end_s)
    if not settle <= start < end <= t[-1] - settle:
        raise ValueError(f"the span {start:g}-{end:g} s must lie within {settle:g}-{t[-1] - settle:g} s after the hit "
                         "(the filters' settling time inside each end)")
    y = x * np.exp(-2j * np.pi * f0_hz * t)
    y[t < 0] = 0.0  # before the hit: the pre-trigger's noise, not the decay
    for q in stages:
        y = decimate(y, q, ftype="fir", zero_phase=True)
    fs_d = fs / np.prod(stages)
    t_d = t[0] + np.arange(y.size) / fs_d
    keep = (t_d >= start - 0.5 / fs_d) & (t_d <= end + 0.5 / fs_d)
    return y[keep], float(fs_d), float(t_d[keep][0]), float(t_d[keep][-1])


def matrix_pencil(y: np.ndarray, *, n_poles: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Hua & Sarkar's matrix pencil of samples ``y`` (shape ``(N,)``, complex): poles ``z`` and
    amplitudes ``a`` with ``y[n] ~ sum_k a_k z_k^n`` (shapes ``(M,)``), the Hankel matrix's singular
    values and ``M`` (the rule of the module's step 3 where ``n_poles`` is None)."""
    y = np.asarray(y, dtype=complex)
    n = y.size
    L = n // 3
    if L < 2:
        raise ValueError(f"{n} samples are too few for a matrix pencil")
    Y = np.lib.stride_tricks.sliding_window_view(y, L + 1)
    _, s, vh = np.linalg.svd(Y, full_matrices=False)
    if n_poles is None:
        n_poles = max(1, int(np.sum(s > max(PENCIL_SV_FLOOR_RATIO * np.median(s), s[0] / PENCIL_SV_DYNAMIC_RANGE))))
    if not 1 <= n_poles <= L:
        raise ValueError(f"n_poles must be 1..{L}, got {n_poles}")
    # Y = U S V^H: the rows of V^H span [1, z, ..., z^L] of each pole (not their conjugates)
    v = vh[:n_poles].T
    z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    a = np.linalg.lstsq(z[None, :] ** np.arange(n)[:, None], y, rcond=None)[0]
    return z, a, s, n_poles


def decay_fit(time_s: np.ndarray, x: np.ndarray, f0_hz: float, *, hit_s: float, stages: tuple[int, ...] = DECAY_STAGES,
              n_poles: int | None = None, t_start_s: float | None = None, t_end_s: float | None = None) -> DecayFit:
    """The poles of ``x``'s free decay within the zoom around ``f0_hz`` (steps 1-3 of the module)."""
    y, fs_d, start, end = zoom(time_s, x, f0_hz, hit_s=hit_s, stages=stages, t_start_s=t_start_s, t_end_s=t_end_s)
    z, a, s, m = matrix_pencil(y, n_poles=n_poles)
    sp = np.log(z) * fs_d + 2j * np.pi * f0_hz
    poles = [DecayPole(float(abs(p) / (2 * np.pi)), float(-p.real / abs(p)), float(abs(amp))) for p, amp in zip(sp, a)]
    poles.sort(key=lambda p: -p.amplitude)
    return DecayFit(tuple(poles), m, s, fs_d, start, end)


def mode_decay(time_s: np.ndarray, x: np.ndarray, f0_hz: float, *, hit_s: float, window_rtol: float, max_damping: float,
               **fit_kw) -> ModeDecay | None:
    """The mode near ``f0_hz`` (step 4 of the module), or None where no physical pole lies within ``window_rtol``.

    ``fit_kw`` go to :func:`decay_fit` (``stages``, ``n_poles``, ``t_start_s``, ``t_end_s``).
    """
    fit = decay_fit(time_s, x, f0_hz, hit_s=hit_s, **fit_kw)
    near = [p for p in fit.poles if abs(p.frequency_hz - f0_hz) <= window_rtol * f0_hz and 0 < p.damping_ratio < max_damping]
    if not near:
        return None
    strong = [p for p in near if p.amplitude >= CLOSE_COMPONENT_FRACTION * near[0].amplitude]
    mode = min(strong, key=lambda p: abs(p.frequency_hz - f0_hz))
    resolution_hz = CLOSE_COMPONENT_LINES * (time_s[-1] - time_s[0]) ** -1
    close = any(p is not mode and abs(p.frequency_hz - mode.frequency_hz) <= resolution_hz for p in strong)
    others = tuple(p for p in strong if p is not mode)
    return ModeDecay(mode.frequency_hz, mode.damping_ratio, mode.amplitude, (mode, *others), close)


def hit_time_s(time_s: np.ndarray, force: np.ndarray) -> float:
    """The hit: the time of the force's largest magnitude."""
    return float(np.asarray(time_s)[int(np.argmax(np.abs(force)))])


@dataclass(frozen=True)
class HitsDecay:
    """One mode's free decay over several hits.

    Attributes
    ----------
    frequency_hz : float
        The frequency asked for (the truth's).
    per_hit : tuple of (ModeDecay or None)
        Each hit's reading, None where it holds no pole near the mode.
    damping_ratio : float
        The median over the hits that hold one (NaN where none does).
    damping_range : tuple of float
        Its least and greatest over those hits.
    decay_frequency_hz : float
        The median of the decay's own frequency.
    close_hits : int
        How many hits flag the mode ``close`` (two components within two lines).
    """

    frequency_hz: float
    per_hit: tuple
    damping_ratio: float
    damping_range: tuple[float, float]
    decay_frequency_hz: float
    close_hits: int


def hits_decay(hits, frequencies_hz, *, window_rtol: float, max_damping: float, **fit_kw) -> tuple[HitsDecay, ...]:
    """:func:`mode_decay` of each mode in each hit, and the median over the hits.

    ``hits`` is a sequence of ``(time_s, force, response)`` arrays (each shape ``(n_t,)``); the
    hit is :func:`hit_time_s` of the force. ``fit_kw`` go to :func:`decay_fit`.
    """
    out = []
    for f0 in frequencies_hz:
        per_hit = tuple(mode_decay(t, x, float(f0), hit_s=hit_time_s(t, force), window_rtol=window_rtol,
                                   max_damping=max_damping, **fit_kw) for t, force, x in hits)
        held = [m for m in per_hit if m is not None]
        zeta = np.array([m.damping_ratio for m in held])
        out.append(HitsDecay(float(f0), per_hit, float(np.median(zeta)) if held else float("nan"),
                             (float(zeta.min()), float(zeta.max())) if held else (float("nan"), float("nan")),
                             float(np.median([m.frequency_hz for m in held])) if held else float("nan"),
                             sum(m.close for m in held)))
    return tuple(out)
