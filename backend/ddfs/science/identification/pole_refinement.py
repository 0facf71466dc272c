"""An accepted mode's pole refined against the measured FRFs around its resonance.

A column's pole is the median over its stable orders (:mod:`.pole_selection`): the damping of a
weak mode converges from above as the order grows, so it depended on where the diagram stopped
(0.34 % at order 64 against 0.25 % at 160 for a 0.2 % mode ten times weaker than the FRF around
it), and a resonance split over two poles left the stronger one off centre. The refinement fits
the data in the mode's window (:func:`~.local_lsfd.window_lines`) with the local LSFD of
:mod:`.local_lsfd` (the mode, the other modes whose half-power bands reach the window, a smooth
background), the other poles held: their residues and the background are solved linearly for every
trial pole (variable projection, Golub & Pereyra 1973), the mode's frequency and damping by scipy's
bounded least squares. Under white noise in the window that is the maximum-likelihood pole, and it
no longer depends on the model order the pole came from. The frequency may move by one half-power
half-width (or one line), the damping up by a factor :data:`DAMPING_FACTOR` and down as far as the
lines resolve it (:data:`MIN_HALF_WIDTH_LINES`); a refinement that ends on a bound keeps the
diagram's pole, and says why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from ddfs.science.identification.local_lsfd import background_columns, line_spacing, local_system, pole_columns
from ddfs.science.identification.lscf import FRF_POWER, FrfKind, pole_frequency_damping

#: The refined damping stays below this factor times the diagram's, and may fall to a third of it
#: at least ...
DAMPING_FACTOR = 3.0
#: ... or lower, down to the damping whose half-power half-width (``zeta f``) is this many frequency
#: lines: a narrower resonance shows at one line only, and the lines no longer measure its damping.
#: Below, the data decide: a column's damping of a lightly damped mode comes from above (the upper
#: half of its orders is described for that reason, :mod:`.pole_selection`), and at one or two
#: lines per half-power band it can lie several times above the resonance the lines show; a pole
#: fitted to noise or to smooth structure runs to the frequency bound or to higher damping instead.
MIN_HALF_WIDTH_LINES = 0.1


def pole_from_frequency_damping(frequency_hz, damping_ratio) -> np.ndarray:
    """Continuous-time poles ``-zeta w + j w sqrt(1 - zeta^2)`` (rad/s) of natural frequencies (Hz)."""
    w = 2 * np.pi * np.asarray(frequency_hz, dtype=np.float64)
    z = np.asarray(damping_ratio, dtype=np.float64)
    return -z * w + 1j * w * np.sqrt(1 - z**2)


@dataclass(frozen=True)
class Refinement:
    """The refined pole (rad/s, as measured: no window correction) and, when it was kept unchanged, why.

    ``bounded``: the best pole in the window lay on the refinement's bounds: the data do not locate
    a resonance near the diagram's pole (a mode's lies within one half-power half-width of it).
    """

    pole: complex
    refined: bool
    note: str = ""
    bounded: bool = False


def refine_pole(frequency_hz: np.ndarray, H: np.ndarray, pole: complex, others: np.ndarray, *, kind: FrfKind,
                max_damping: float) -> Refinement:
    """Refine one pole on its window (module docstring).

    Parameters
    ----------
    frequency_hz : numpy.ndarray
        Shape ``(n_w,)``, Hz: the window's lines.
    H : numpy.ndarray
        Complex, shape ``(n_frf, n_w)``: the measured FRFs there.
    pole : complex
        Starting pole, rad/s, upper half plane, as measured.
    others : numpy.ndarray
        Complex: the other poles that reach the window, held.
    kind : {'receptance', 'mobility', 'accelerance'}
    max_damping : float
        Upper bound of the damping ratio.

    Returns
    -------
    Refinement
    """
    f0, z0 = (float(v[0]) for v in pole_frequency_damping(np.array([pole])))
    if frequency_hz.shape[0] < 4 or not 0 < z0 < max_damping:
        return Refinement(complex(pole), False, "too few lines or an unphysical damping to refine")
    reach = max(z0 * f0, line_spacing(frequency_hz))
    rhs = np.vstack([H.real.T, H.imag.T])  # (2 n_w, n_frf)
    scale = float(np.sqrt(np.mean(rhs**2)))
    if not scale > 0:
        return Refinement(complex(pole), False, "no data in the window to refine on")
    rhs = rhs / scale
    others = np.atleast_1d(np.asarray(others, dtype=np.complex128))

    def trial(x: np.ndarray) -> complex:
        return complex(pole_from_frequency_damping(f0 + x[0] * reach, z0 * np.exp(x[1])))

    residual = _projected_residual(frequency_hz, rhs, others, kind, trial)

    resolved = MIN_HALF_WIDTH_LINES * line_spacing(frequency_hz) / f0
    lower = np.array([-1.0, min(-np.log(DAMPING_FACTOR), np.log(resolved / z0))])
    upper = np.array([1.0, min(np.log(DAMPING_FACTOR), np.log(max_damping / z0))])
    start = np.zeros(2)
    solution = scipy.optimize.least_squares(residual, start, bounds=(lower, upper), method="trf", x_scale=np.array([0.1, 0.1]),
                                            xtol=1e-10, ftol=1e-12, gtol=1e-12, max_nfev=200)
    span = upper - lower
    if np.any(solution.x - lower < 1e-6 * span) or np.any(upper - solution.x < 1e-6 * span):
        f1, z1 = f0 + solution.x[0] * reach, z0 * np.exp(solution.x[1])
        return Refinement(complex(pole), False, f"the best resonance in its window lies on the refinement's bound ({f1:.4g} Hz, "
                          f"damping {100 * z1:.3g} % against {f0:.4g} Hz, {100 * z0:.3g} %; the bounds are one half-power "
                          f"half-width, a factor {DAMPING_FACTOR:g} up in damping and a half-width of {MIN_HALF_WIDTH_LINES:g} line down): the "
                          "diagram's pole is kept", bounded=True)
    if not solution.cost <= 0.5 * float(np.sum(residual(start) ** 2)):
        return Refinement(complex(pole), False, "the refinement did not improve the fit: the diagram's pole is kept")
    return Refinement(trial(solution.x), True)


#: Least singular value (of columns scaled to unit norm) at which :func:`_projected_residual` projects
#: on the held columns' factor; below it, or where the trial pole's columns come that near them, each
#: residual is the full least squares of before (``lstsq``, which cuts singular values at ``n eps``).
PROJECTION_MIN_SINGULAR = 1e-6


def _projected_residual(frequency_hz: np.ndarray, rhs: np.ndarray, others: np.ndarray, kind: FrfKind, trial):
    """The variable-projection residual ``x -> rhs - P(x) rhs`` of :func:`refine_pole`, ``P(x)`` the
    projection on the columns of the trial pole ``trial(x)``, the held poles ``others`` and the
    background (:func:`~.local_lsfd.local_system`, scaled to unit norm), raveled as before.

    The held columns do not move with ``x``: they are factored once (QR), the data projected off them
    once, and each residual projects only the trial pole's two columns (``P = P_F + P_T'`` with ``T'``
    the trial's columns less their part in the held ones' span, orthogonalised twice). The least
    squares the optimiser sees are the same to rounding, without a factorisation of the whole
    system per call (the ruler's extraction makes 56,000 of them: 15.7 of its 45 s under a profiler
    as full ``lstsq``)."""
    fixed = np.hstack([pole_columns(frequency_hz, others, kind), background_columns(frequency_hz)])
    norms = np.linalg.norm(fixed, axis=0)
    q_fixed, r_fixed = np.linalg.qr(fixed / np.where(norms > 0, norms, 1.0))
    singular = np.linalg.svd(r_fixed, compute_uv=False)

    def full(x: np.ndarray) -> np.ndarray:
        system = local_system(frequency_hz, np.concatenate([[trial(x)], others]), kind)
        system = system / np.linalg.norm(system, axis=0)
        coef, *_ = np.linalg.lstsq(system, rhs, rcond=None)
        return (rhs - system @ coef).ravel()

    if not np.all(norms > 0) or not singular[-1] >= PROJECTION_MIN_SINGULAR:
        return full
    rhs_off = rhs - q_fixed @ (q_fixed.T @ rhs)
    jw = 2j * np.pi * frequency_hz
    factor = jw ** FRF_POWER[kind]
    n_w = frequency_hz.shape[0]

    def projected(x: np.ndarray) -> np.ndarray:
        s = trial(x)
        a, b = factor / (jw - s), factor / (jw - np.conj(s))  # pole_columns' terms, for one pole
        plus, minus = a + b, 1j * (a - b)
        own = np.empty((2 * n_w, 2))
        own[:n_w, 0], own[:n_w, 1], own[n_w:, 0], own[n_w:, 1] = plus.real, minus.real, plus.imag, minus.imag
        own /= np.sqrt(np.sum(own * own, axis=0))
        off = own - q_fixed @ (q_fixed.T @ own)
        off -= q_fixed @ (q_fixed.T @ off)
        # Gram-Schmidt of the two columns, each orthogonalised twice (a QR call costs more than the rest);
        # unit columns that leave less than PROJECTION_MIN_SINGULAR off the others are near dependent.
        length = np.sqrt(off[:, 0] @ off[:, 0])
        if not length >= PROJECTION_MIN_SINGULAR:
            return full(x)
        first = off[:, 0] / length
        second = off[:, 1] - first * (first @ off[:, 1])
        second -= first * (first @ second)
        length = np.sqrt(second @ second)
        if not length >= PROJECTION_MIN_SINGULAR:
            return full(x)
        basis = np.column_stack([first, second / length])
        return (rhs_off - basis @ (basis.T @ rhs_off)).ravel()

    return projected
