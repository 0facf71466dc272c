"""LSFD on the lines around one resonance: the poles that reach it and a smooth local background.

Tests of a mode and the refinement of its pole look at the data near its resonance only. A
least-squares fit over the whole band trades misfit between regions: an unmodelled strong mode at a
band edge (the demo's 448 Hz mode in a 20-450 Hz band) left a misfit 70 times the FRF's own power
around its 37 Hz mode, and that mode "explained" less than nothing. Near a resonance, the modes
that reach the window (and, among modes already accepted, those near enough for their tails to
bend there: :func:`reaching`) are fitted with their poles; every other mode contributes a smooth
tail, which a complex constant and slope per FRF take up (the local residual terms)::

    H_o(w) = (jw)^p sum_r [A_or / (jw - s_r) + A_or* / (jw - s_r*)] + c_o0 + c_o1 x,   w in the window

``x`` the line's place in the window (-1 ... 1), ``p`` = 0, 1, 2 for receptance, mobility,
accelerance; one real least-squares problem for all FRFs, columns scaled to unit norm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddfs.science.identification.lscf import FRF_POWER, FrfKind, pole_frequency_damping

#: Half-width of a mode's window in half-power half-widths (``zeta f``) ...
WINDOW_HALF_WIDTHS = 5.0
#: ... and in frequency lines at least (a lightly damped mode spans a line or two).
WINDOW_MIN_LINES = 10
#: Real unknowns per FRF of the background: a complex constant and a complex slope.
BACKGROUND_UNKNOWNS = 4


def line_spacing(frequency_hz: np.ndarray) -> float:
    """The frequency step, Hz (1 for a single line)."""
    return float(np.median(np.diff(frequency_hz))) if frequency_hz.shape[0] > 1 else 1.0


def window_lines(frequency_hz: np.ndarray, frequency_hz_mode: float, damping_ratio: float, *, df: float | None = None) -> np.ndarray:
    """Lines (bool, shape ``(n_f,)``) within ``max(5 zeta f, 10 df)`` of a mode at ``f``; ``df`` the
    lines' :func:`line_spacing` when the caller has it (a median over the band, on every call otherwise)."""
    df = line_spacing(frequency_hz) if df is None else df
    reach = max(WINDOW_HALF_WIDTHS * damping_ratio * frequency_hz_mode, WINDOW_MIN_LINES * df)
    return np.abs(frequency_hz - frequency_hz_mode) <= reach


#: A mode this many window half-widths from the window's centre, or nearer, has a tail the
#: background's straight line cannot follow (the line leaves (w/d)^2 of it: 1 % at 10): it is
#: fitted with its own pole when it is one of the modes.
TAIL_REACH = 10.0


def reaching(frequency_hz_window: np.ndarray, poles: np.ndarray, *, tails: bool = False) -> np.ndarray:
    """Which poles (bool) have their half-power band overlap the window's span; with ``tails``,
    also those within :data:`TAIL_REACH` half-widths of the window (for fits among modes only:
    among candidates, the extra noise poles would fit the noise the tests measure)."""
    fn, zeta = pole_frequency_damping(poles)
    lo, hi = float(frequency_hz_window[0]), float(frequency_hz_window[-1])
    inside = (fn + zeta * fn >= lo) & (fn - zeta * fn <= hi)
    if not tails:
        return inside
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    return inside | (np.abs(fn - centre) <= TAIL_REACH * half)


@dataclass(frozen=True)
class LocalFit:
    """A local LSFD.

    Attributes
    ----------
    residues : numpy.ndarray
        Complex, shape ``(n_frf, n_poles)``.
    misfit_power : numpy.ndarray
        ``sum_o |H_o - fit_o|^2`` per line of the window, shape ``(n_w,)``.
    dof_lines : float
        Lines' worth of data left after the fit: ``n_w - n_poles - 2`` (each pole takes one complex
        residue per FRF, the background two), at least 1.
    """

    residues: np.ndarray
    misfit_power: np.ndarray
    dof_lines: float

    @property
    def noise_power(self) -> float:
        """Noise power per line (summed over the FRFs) the fit leaves."""
        return float(np.sum(self.misfit_power)) / self.dof_lines


def pole_columns(frequency_hz: np.ndarray, poles: np.ndarray, kind: FrfKind) -> np.ndarray:
    """The poles' own columns of :func:`local_system` (``Re A``, ``Im A`` of each, stacked ``[re; im]``),
    shape ``(2 n_w, 2 n_poles)``."""
    jw = 2j * np.pi * frequency_hz
    factor = jw ** FRF_POWER[kind]
    poles = np.atleast_1d(poles)
    a = factor[:, None] / (jw[:, None] - poles[None, :])
    b = factor[:, None] / (jw[:, None] - np.conj(poles)[None, :])
    block = np.empty((frequency_hz.shape[0], 2 * poles.shape[0]), dtype=np.complex128)
    block[:, 0::2], block[:, 1::2] = a + b, 1j * (a - b)
    return np.vstack([block.real, block.imag])


def background_columns(frequency_hz: np.ndarray) -> np.ndarray:
    """The background's columns of :func:`local_system` (a complex constant and slope), shape ``(2 n_w, 4)``."""
    span = max(float(frequency_hz[-1] - frequency_hz[0]), np.finfo(float).tiny)
    x = 2.0 * (frequency_hz - frequency_hz[0]) / span - 1.0
    one = np.ones_like(frequency_hz, dtype=np.complex128)
    block = np.column_stack([one, 1j * one, x, 1j * x])
    return np.vstack([block.real, block.imag])


def local_system(frequency_hz: np.ndarray, poles: np.ndarray, kind: FrfKind) -> np.ndarray:
    """The real columns (stacked ``[re; im]``, shape ``(2 n_w, 2 n_poles + 4)``) of the poles' terms
    (``Re A``, ``Im A`` of each: :func:`pole_columns`) and of the background (:func:`background_columns`)."""
    return np.hstack([pole_columns(frequency_hz, poles, kind), background_columns(frequency_hz)])


def local_fit(frequency_hz: np.ndarray, H: np.ndarray, poles: np.ndarray, kind: FrfKind) -> LocalFit:
    """Residues of ``poles`` and the background on a window's lines.

    Parameters
    ----------
    frequency_hz : numpy.ndarray
        Shape ``(n_w,)``, Hz.
    H : numpy.ndarray
        Complex, shape ``(n_frf, n_w)``: the measured FRFs there.
    poles : numpy.ndarray
        Complex, rad/s, as measured.
    kind : {'receptance', 'mobility', 'accelerance'}

    Returns
    -------
    LocalFit
    """
    poles = np.atleast_1d(np.asarray(poles, dtype=np.complex128))
    system = local_system(frequency_hz, poles, kind)
    norms = np.linalg.norm(system, axis=0)
    norms[norms == 0] = 1.0
    rhs = np.vstack([H.real.T, H.imag.T])
    coef, *_ = np.linalg.lstsq(system / norms, rhs, rcond=None)
    residual = rhs - (system / norms) @ coef
    coef = coef / norms[:, None]
    n_p = poles.shape[0]
    residues = (coef[0 : 2 * n_p : 2] + 1j * coef[1 : 2 * n_p : 2]).T
    n_w = frequency_hz.shape[0]
    misfit = np.sum(residual[:n_w] ** 2 + residual[n_w:] ** 2, axis=1)
    return LocalFit(residues, misfit, float(max(n_w - n_p - BACKGROUND_UNKNOWNS / 2, 1)))


def pole_term(frequency_hz: np.ndarray, pole: complex, residues: np.ndarray, kind: FrfKind) -> np.ndarray:
    """One mode's term ``(jw)^p (A / (jw - s) + A* / (jw - s*))`` per FRF, shape ``(n_frf, n_f)``."""
    jw = 2j * np.pi * np.asarray(frequency_hz, dtype=np.float64)
    factor = jw ** FRF_POWER[kind]
    A = np.asarray(residues, dtype=np.complex128)[:, None]
    return factor[None, :] * (A / (jw - pole) + np.conj(A) / (jw - np.conj(pole)))
