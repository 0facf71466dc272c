"""Least-squares complex-frequency (LSCF, PolyMAX-type) poles over model orders, and LSFD residues.

The stabilisation diagram built from these poles and the selection of modes on it are in
:mod:`ddfs.science.identification.pole_selection`.

Pole estimation (Guillaume et al. 2003, "A poly-reference implementation of the least-squares
complex frequency-domain estimator"; Peeters et al. 2004, "The PolyMAX frequency-domain method"),
here in its common-denominator form: every FRF ``H_o`` of the band ``[f_min, f_max]`` is modelled as

    H_o(w) = N_o(z) / D(z),   z = exp(j w dt),   N_o, D real polynomials of degree n,

with ``dt = 1 / (2 f_max)``: the band normalisation that maps ``f_max`` to ``z = -1`` so the
basis ``z^k`` stays on the unit circle and the normal equations stay well conditioned. The
linearised least-squares problem ``min sum_o sum_k |N_o(z_k) - H_o(w_k) D(z_k)|^2`` is reduced to
the denominator alone::

    R = Re(X^H X),  S_o = Re(X^H Y_o),  T_o = Re(Y_o^H Y_o),  M = sum_o (T_o - S_o^T R^-1 S_o),

``X[k, j] = z_k^j`` and ``Y_o[k, j] = -H_o(w_k) z_k^j``. These are Toeplitz, built from moments
``sum_k c_k z_k^m``, so every model order reuses one set of sums (and one Cholesky factor, see
:class:`LscfEstimator`). With ``alpha_n = 1``,
``alpha[:n] = -M[:n, :n]^-1 M[:n, n]``; the poles are the roots ``z_r`` of ``D`` mapped to the
continuous-time plane by ``s_r = ln(z_r) / dt``. Frequency and damping follow from
``s = -zeta w_n + j w_n sqrt(1 - zeta^2)``: ``f_n = |s| / (2 pi)``, ``zeta = -Re(s) / |s|``.

Mode shapes for the MAC stability check come from the numerators, ``N_o(z_r) / D'(z_r)`` (the
z-domain residue, proportional to the s-domain one by a factor common to all FRFs); the reported
shapes come from an LSFD fit with the selected poles fixed (:func:`lsfd`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Literal, Mapping, Sequence

import numpy as np
import scipy.linalg

from ddfs.science.errors import InvalidInput

FrfKind = Literal["receptance", "mobility", "accelerance"]
FRF_POWER = {"receptance": 0, "mobility": 1, "accelerance": 2}


class LscfError(InvalidInput):
    """Invalid arguments for LSCF, stabilisation or LSFD."""


#: The bounds :func:`check_fields` knows: the test and how the message says it.
FIELD_BOUNDS: dict[str, tuple[Callable[[float], bool], str]] = {
    "> 0": (lambda v: v > 0, "must be > 0"),
    ">= 0": (lambda v: v >= 0, "must be >= 0"),
    ">= 1": (lambda v: v >= 1, "must be >= 1"),
    "[0, 1]": (lambda v: 0 <= v <= 1, "must be in [0, 1]"),
    "(0, 1]": (lambda v: 0 < v <= 1, "must be in (0, 1]"),
}


def check_fields(settings: object, bounds: Mapping[str, Sequence[str]]) -> None:
    """Refuse a settings object (a criteria dataclass) with a field outside its bound.

    Parameters
    ----------
    settings : object
    bounds : mapping of str to sequence of str
        A bound of :data:`FIELD_BOUNDS` (``"> 0"``, ``">= 0"``, ``">= 1"``, ``"[0, 1]"``,
        ``"(0, 1]"``) to the names of the fields it holds for.

    Raises
    ------
    LscfError
        Naming the first field outside its bound and its value (NaN is outside every bound).
    """
    for bound, names in bounds.items():
        test, says = FIELD_BOUNDS[bound]
        for name in names:
            value = getattr(settings, name)
            if not test(value):
                raise LscfError(f"{name} {says}, got {value}")


def pole_frequency_damping(poles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequency (Hz) and damping ratio of continuous-time poles ``s = -zeta w + j w_d``."""
    poles = np.asarray(poles, dtype=np.complex128)
    w = np.abs(poles)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(w > 0, -poles.real / w, 0.0)
    return w / (2 * np.pi), zeta


def remove_exponential_window(poles: np.ndarray, tau_s: float | None) -> np.ndarray:
    """Undo an exponential window ``exp(-t / tau)``: it moved every pole by ``-1 / tau``.

    To first order this subtracts ``zeta_added = 1 / (w_n tau)`` from each damping ratio; the shift
    of the pole is exact when the window was applied to force and response alike.
    """
    poles = np.asarray(poles, dtype=np.complex128)
    if tau_s is None:
        return poles
    if not tau_s > 0:
        raise LscfError(f"window tau must be > 0 s, got {tau_s}")
    return poles + 1.0 / tau_s


def _band(frequency_hz: np.ndarray, frf: np.ndarray, f_min: float, f_max: float) -> tuple[np.ndarray, np.ndarray]:
    frequency_hz = np.asarray(frequency_hz, dtype=np.float64)
    frf = np.asarray(frf, dtype=np.complex128)
    if frf.ndim != 2 or frf.shape[1] != frequency_hz.shape[0]:
        raise LscfError(f"frf must be (n_frf, n_f) with n_f = {frequency_hz.shape[0]}, got {frf.shape}")
    if not 0 <= f_min < f_max:
        raise LscfError(f"need 0 <= f_min < f_max, got f_min={f_min}, f_max={f_max}")
    keep = (frequency_hz >= f_min) & (frequency_hz <= f_max) & np.all(np.isfinite(frf), axis=0)
    if np.count_nonzero(keep) < 4:
        raise LscfError(f"fewer than 4 finite FRF lines in [{f_min}, {f_max}] Hz")
    return frequency_hz[keep], frf[:, keep]


#: Frequency lines per block of the moment sums: bounds the (lines x lags) basis in memory
#: (2048 x 321 complex: 10 MB at order 160) for FRFs of any length.
MOMENT_BLOCK_LINES = 2048


def _moments(normalised_frequency: np.ndarray, H: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Toeplitz moments of the reduced normal equations for lags ``-n ... n``.

    With ``z_k = exp(j 2 pi f_k dt)``: ``R[i, j] = Re sum_k z_k^(j - i)``,
    ``S_o[i, j] = -Re sum_k H_o(w_k) z_k^(j - i)`` and ``T[i, j] = Re sum_k sum_o |H_o|^2 z_k^(j - i)``,
    returned indexed by lag ``m + n``; summed block by block of :data:`MOMENT_BLOCK_LINES` lines.
    """
    lags = np.arange(-n, n + 1)
    r = np.zeros(2 * n + 1, dtype=np.complex128)
    s = np.zeros((H.shape[0], 2 * n + 1), dtype=np.complex128)
    t = np.zeros(2 * n + 1, dtype=np.complex128)
    power = (np.abs(H) ** 2).sum(axis=0)
    for start in range(0, normalised_frequency.shape[0], MOMENT_BLOCK_LINES):
        block = slice(start, start + MOMENT_BLOCK_LINES)
        basis = np.exp(1j * 2 * np.pi * normalised_frequency[block, None] * lags[None, :])  # z_k^m
        r += basis.sum(axis=0)
        s += H[:, block] @ basis
        t += power[block] @ basis
    return r.real, -s.real, t.real


@dataclass(frozen=True)
class OrderEstimate:
    """LSCF poles of one model order.

    Attributes
    ----------
    order : int
        Denominator degree (at most ``order / 2`` modes).
    poles : numpy.ndarray
        Complex, shape ``(n_p,)``, rad/s: upper half plane, stable, inside the band, by frequency,
        window-corrected when a window tau was given.
    shapes : numpy.ndarray
        Complex, shape ``(n_frf, n_p)``: z-domain residues ``N_o(z_r) / D'(z_r)``, for MAC only.
    """

    order: int
    poles: np.ndarray
    shapes: np.ndarray


#: Largest condition number of the normal equations' ``R`` at which an order is solved. A band
#: ``[f_min, f_max]`` fills only part of the unit circle (``f_min / f_max`` of it is empty), and
#: ``R`` then has about ``(1 - f_min / f_max) (n + 1)`` eigenvalues of weight; the others fall by
#: decades per order (300-900 Hz: 5.6e-16 of the largest at order 34, where the Cholesky factor
#: still exists, and whether it existed at 34 or at 36 depended on the size of the matrix it was
#: computed in). Orders past the bound are rounding more than data; 1e12 leaves four digits.
NORMAL_EQUATIONS_COND_MAX = 1e12


def _determined_order(R: np.ndarray) -> int:
    """The highest even order ``m`` whose leading block ``R[:m+1, :m+1]`` has a condition number
    within :data:`NORMAL_EQUATIONS_COND_MAX` (bisection: the condition grows with the block)."""
    def conditioned(m: int) -> bool:
        eig = np.linalg.eigvalsh(R[: m + 1, : m + 1])
        return bool(eig[0] > 0 and eig[-1] <= NORMAL_EQUATIONS_COND_MAX * eig[0])

    top = (R.shape[0] - 1) // 2 * 2
    if conditioned(top):
        return top
    lo, hi = 0, top  # conditioned(lo) (a 1 x 1 block), not conditioned(hi)
    while hi - lo > 2:
        mid = (lo + hi) // 4 * 2
        if mid <= lo:
            mid = lo + 2
        if conditioned(mid):
            lo = mid
        else:
            hi = mid
    return lo


class LscfEstimator:
    """The reduced normal equations of the band, built once, solved for any order up to ``max_order``.

    With ``R = L L^T`` (Cholesky) and ``W_o = L^-1 S_o``, ``S_o^T R^-1 S_o = W_o^T W_o``. The Cholesky
    factor of a leading block of ``R`` is the leading block of ``L``, and ``L^-1`` acting on the first
    ``m`` rows only needs those rows, so the order-``n`` system (``m = n + 1``) is::

        M_n = T[:m, :m] - sum_o W_o[:m, :m]^T W_o[:m, :m]

    and the sum over the first ``m`` rows grows by two rows per order: all orders cost about what
    one costs with per-order solves. ``R`` loses rank at orders the band cannot carry (a band far
    from 0 Hz, a narrow band at a high order); :attr:`max_order` is then lowered to the highest
    order whose block is well conditioned (:data:`NORMAL_EQUATIONS_COND_MAX`) and
    :attr:`order_limit_reason` says so.

    Parameters
    ----------
    frequency_hz : array_like
        Shape ``(n_f,)``, Hz.
    frf : array_like
        Complex, shape ``(n_frf, n_f)``: all FRFs sharing the poles.
    f_min, f_max : float
        Band fitted, Hz.
    max_order : int
        Highest denominator degree that will be asked for.
    window_tau_s : float, optional
        Exponential-window time constant to correct the poles for (s).
    """

    def __init__(self, frequency_hz, frf, *, f_min: float, f_max: float, max_order: int, window_tau_s: float | None = None):
        if max_order < 2:
            raise LscfError(f"need max_order >= 2, got {max_order}")
        f, H = _band(frequency_hz, frf, f_min, f_max)
        if 2 * f.shape[0] < max_order + 1:
            raise LscfError(f"max_order {max_order} is too high for {f.shape[0]} frequency lines in the band")
        self.f_min, self.f_max, self.window_tau_s = float(f_min), float(f_max), window_tau_s
        self.n_lines = int(f.shape[0])
        self.dt = 1.0 / (2.0 * f_max)
        n = max_order
        r_moments, s_moments, t_moments = _moments(f * self.dt, H, n)
        idx = np.arange(n + 1)
        lag_matrix = idx[None, :] - idx[:, None] + n  # (i, j) -> index of lag j - i
        R = r_moments[lag_matrix]
        S = s_moments[:, lag_matrix]  # (n_frf, n+1, n+1)
        self.order_limit_reason = ""
        usable = _determined_order(R)
        if usable < n:
            if usable < 2:
                raise LscfError(f"the band [{f_min}, {f_max}] Hz is too narrow for any LSCF order (normal equations singular)")
            self.order_limit_reason = (f"orders above {usable} are not determined by the band [{f_min:g}, {f_max:g}] Hz "
                                       f"(the condition number of their normal equations exceeds {NORMAL_EQUATIONS_COND_MAX:.0e}); "
                                       f"the diagram stops at {usable}")
            n = usable
            R, S = R[: n + 1, : n + 1], S[:, : n + 1, : n + 1]
        L, info = scipy.linalg.lapack.dpotrf(R, lower=1)
        if info > 0:
            raise LscfError(f"the normal equations of the band [{f_min:g}, {f_max:g}] Hz are not positive definite at order {n}")
        self.max_order = n
        self._L = np.tril(L[: n + 1, : n + 1])
        W = scipy.linalg.solve_triangular(self._L, S.transpose(1, 0, 2).reshape(n + 1, -1), lower=True)
        self._W = W.reshape(n + 1, S.shape[0], n + 1).transpose(1, 0, 2)  # (n_frf, n+1, n+1)
        self._T = t_moments[lag_matrix][: n + 1, : n + 1]
        self._cache: dict[int, OrderEstimate] = {}
        # Running sum_o W_o[:m, :]^T W_o[:m, :] for m = order + 1, kept per even order.
        self._gram: dict[int, np.ndarray] = {}
        running = np.zeros((n + 1, n + 1))
        for row in range(n + 1):
            block = self._W[:, row, :]  # (n_frf, n+1)
            running += block.T @ block
            if row % 2 == 0 and row >= 2:  # m = row + 1 rows summed: order = row
                self._gram[row] = running[: row + 1, : row + 1].copy()

    def orders(self, min_order: int = 2, max_order: int | None = None) -> list[OrderEstimate]:
        """Poles of every even order from ``min_order`` to ``max_order`` (default :attr:`max_order`)."""
        top = self.max_order if max_order is None else min(max_order, self.max_order)
        if min_order < 2 or min_order > top:
            raise LscfError(f"need 2 <= min_order <= max_order, got {min_order}, {top}")
        return [self.order(n) for n in range(min_order + (min_order % 2), top + 1, 2)]

    def order(self, order: int) -> OrderEstimate:
        """Poles and z-domain residues of one even order (cached)."""
        if order in self._cache:
            return self._cache[order]
        if order % 2 or not 2 <= order <= self.max_order:
            raise LscfError(f"order must be even in [2, {self.max_order}], got {order}")
        m = order + 1
        M = self._T[:m, :m] - self._gram[order]
        alpha = np.empty(m)
        alpha[order] = 1.0
        alpha[:order] = _denominator(M, order, f"the band [{self.f_min:g}, {self.f_max:g}] Hz")
        # Numerators beta_o = -R^-1 S_o alpha = -L^-T (W_o alpha), on the leading block.
        w_alpha = self._W[:, :m, :m] @ alpha  # (n_frf, m)
        beta = -scipy.linalg.solve_triangular(self._L[:m, :m], w_alpha.T, lower=True, trans="T").T
        estimate = _order_estimate(order, alpha, beta, lambda z: remove_exponential_window(np.log(z) / self.dt, self.window_tau_s),
                                   self.f_min, self.f_max)
        self._cache[order] = estimate
        return estimate


def _denominator(M: np.ndarray, order: int, where: str) -> np.ndarray:
    """``alpha[:order] = -M[:order, :order]^-1 M[:order, order]`` (module docstring, with ``alpha_n = 1``).

    ``M`` depends on the data: FRFs that are zero over a stretch of the band (zero-filled lines)
    can make it exactly singular where ``R``, the band's geometry alone, is well conditioned. Its
    condition is not bounded as ``R``'s is (:data:`NORMAL_EQUATIONS_COND_MAX`): noise-free FRFs
    make it nearly singular at every order above twice their modes' count, and those orders still
    give the modes' poles; only an exact singularity, which has no solution, is refused.

    Raises
    ------
    LscfError
        When ``M[:order, :order]`` is singular, naming the order and ``where`` (the band or window).
    """
    try:
        return np.linalg.solve(M[:order, :order], -M[:order, order])
    except np.linalg.LinAlgError:
        raise LscfError(f"the FRFs on {where} do not determine the denominator of order {order} "
                        "(its normal equations are singular: are lines of the FRFs zero-filled?)") from None


def _order_estimate(order: int, alpha: np.ndarray, beta: np.ndarray, pole_of, f_min: float, f_max: float) -> OrderEstimate:
    """The poles of the denominator ``alpha`` (coefficients from ``z^0``) that are stable, of positive
    frequency and in ``[f_min, f_max]``, by frequency, with the residues of the numerators ``beta``
    (``(n_frf, order + 1)``) at them, ``b(z_r) / a'(z_r)``; ``pole_of`` maps the roots ``z_r`` to poles, rad/s."""
    roots = np.roots(alpha[::-1]).astype(np.complex128)
    s = pole_of(roots)
    fn, _ = pole_frequency_damping(s)
    keep = (s.imag > 0) & (s.real < 0) & (fn >= f_min) & (fn <= f_max)
    roots, s = roots[keep], s[keep]
    by_frequency = np.argsort(s.imag)
    roots, s = roots[by_frequency], s[by_frequency]
    shapes = (np.array([np.polyval(b[::-1], roots) for b in beta]) / np.polyval(np.polyder(alpha[::-1]), roots)[None, :]
              if roots.size else np.zeros((beta.shape[0], 0), dtype=np.complex128))
    return OrderEstimate(order, s, shapes)


def lscf_orders(
    frequency_hz: np.ndarray,
    frf: np.ndarray,
    *,
    f_min: float,
    f_max: float,
    max_order: int,
    min_order: int = 2,
    window_tau_s: float | None = None,
) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """LSCF poles for every even order from ``min_order`` to ``max_order``.

    Parameters
    ----------
    frequency_hz : array_like
        Shape ``(n_f,)``, Hz.
    frf : array_like
        Complex, shape ``(n_frf, n_f)``: all FRFs sharing the poles (any outputs and inputs).
    f_min, f_max : float
        Band fitted, Hz.
    max_order, min_order : int
        Denominator degrees (a degree ``n`` gives at most ``n / 2`` modes).
    window_tau_s : float, optional
        Exponential-window time constant to correct for (s).

    Returns
    -------
    list of (order, poles, shapes)
        ``poles`` (rad/s, upper half plane, stable, in band after correction) and ``shapes``
        ``(n_frf, n_p)`` z-domain residues.
    """
    if max_order < 2 or min_order < 2 or min_order > max_order:
        raise LscfError(f"need 2 <= min_order <= max_order, got {min_order}, {max_order}")
    estimator = LscfEstimator(frequency_hz, frf, f_min=f_min, f_max=f_max, max_order=max_order, window_tau_s=window_tau_s)
    return [(e.order, e.poles, e.shapes) for e in estimator.orders(min_order)]


@dataclass(frozen=True)
class LsfdFit:
    """Residues of the selected poles (and residual terms) for every FRF.

    Attributes
    ----------
    residues : numpy.ndarray
        Complex, shape ``(n_frf, n_modes)``: ``A`` in ``A / (jw - s) + A* / (jw - s*)`` of the
        receptance form (m/N per s for receptance data).
    lower_residuals, upper_residuals : numpy.ndarray
        Real, shape ``(n_frf,)``: coefficients of ``1 / (jw)^2`` and of ``1`` in the receptance form.
    reconstruction : numpy.ndarray
        Complex, shape ``(n_frf, n_f)``: the fitted FRFs on the fitted band, in the data's form.
    frequency_hz : numpy.ndarray
        Shape ``(n_f,)``: the fitted band.
    """

    residues: np.ndarray
    lower_residuals: np.ndarray
    upper_residuals: np.ndarray
    reconstruction: np.ndarray
    frequency_hz: np.ndarray


def lsfd_columns(frequency_hz: np.ndarray, poles: np.ndarray, kind: FrfKind, *, lower_residual: bool = True,
                 upper_residual: bool = True) -> np.ndarray:
    """The complex LSFD columns of :class:`LsfdProblem` on ``frequency_hz`` (shape ``(n_f, 2 n_poles
    + residual terms)``): ``(jw)^p (a + b)`` and ``(jw)^p j (a - b)`` of each pole, then the residual
    terms ``(jw)^p / (jw)^2`` and ``(jw)^p``."""
    jw = 1j * 2 * np.pi * np.asarray(frequency_hz, dtype=np.float64)
    factor = jw ** FRF_POWER[kind]
    poles = np.asarray(poles, dtype=np.complex128).ravel()
    a = 1.0 / (jw[:, None] - poles[None, :])
    b = 1.0 / (jw[:, None] - np.conj(poles)[None, :])
    columns = np.empty((jw.shape[0], 2 * poles.shape[0] + int(lower_residual) + int(upper_residual)), dtype=np.complex128)
    columns[:, 0 : 2 * poles.shape[0] : 2] = (a + b) * factor[:, None]  # real part of A
    columns[:, 1 : 2 * poles.shape[0] : 2] = 1j * (a - b) * factor[:, None]  # imaginary part of A
    rest = ([factor / jw**2] if lower_residual else []) + ([factor] if upper_residual else [])
    for k, column in enumerate(rest):
        columns[:, 2 * poles.shape[0] + k] = column
    return columns


class LsfdProblem:
    """The LSFD basis of a set of poles on a band, to fit with all of them or any subset.

    Per FRF, ``H(w) = (jw)^p [sum_r A_r / (jw - s_r) + A_r* / (jw - s_r*) + LR / (jw)^2 + UR]`` with
    ``p`` = 0, 1, 2 for receptance, mobility, accelerance: one real linear least-squares problem
    shared by all FRFs (columns scaled to unit norm for conditioning). Pole ``r`` owns columns
    ``2r`` and ``2r + 1`` (``(jw)^p (a + b)`` and ``(jw)^p j (a - b)`` with ``a = 1 / (jw - s)``,
    ``b = 1 / (jw - s*)``, whose real coefficients are ``Re A`` and ``Im A``); the residual terms
    follow. Leaving a pole out of a fit (:meth:`fit` with ``use``) is how
    :mod:`ddfs.science.identification.mode_confirmation` asks what a mode explains.

    Parameters
    ----------
    frequency_hz, frf : array_like
        Shapes ``(n_f,)`` and ``(n_frf, n_f)``.
    poles : array_like
        Complex, shape ``(n_modes,)``, rad/s, upper half plane: the poles of the data as measured
        (before any window correction).
    f_min, f_max : float
        Band, Hz.
    kind : {'receptance', 'mobility', 'accelerance'}
    lower_residual, upper_residual : bool
        Include the out-of-band terms.
    """

    def __init__(self, frequency_hz, frf, poles, *, f_min: float, f_max: float, kind: FrfKind = "accelerance",
                 lower_residual: bool = True, upper_residual: bool = True):
        if kind not in FRF_POWER:
            raise LscfError(f"kind must be one of {tuple(FRF_POWER)}, got {kind!r}")
        f, H = _band(frequency_hz, frf, f_min, f_max)
        f_pos = f > 0
        self.frequency_hz, self.H = f[f_pos], H[:, f_pos]  # the residual terms are singular at 0 Hz
        self.poles = np.asarray(poles, dtype=np.complex128).ravel()
        self.kind = kind
        self.lower_residual, self.upper_residual = lower_residual, upper_residual
        self.basis = lsfd_columns(self.frequency_hz, self.poles, kind, lower_residual=lower_residual, upper_residual=upper_residual)

    def fit(self, use: np.ndarray | None = None) -> LsfdFit:
        """Residues of the poles in ``use`` (a boolean mask over :attr:`poles`; all by default)."""
        n_m = self.poles.shape[0]
        use = np.ones(n_m, dtype=bool) if use is None else np.asarray(use, dtype=bool)
        kept = np.flatnonzero(use)
        cols = np.concatenate([np.ravel(np.column_stack([2 * kept, 2 * kept + 1])),
                               np.arange(2 * n_m, self.basis.shape[1])]).astype(int)
        basis = self.basis[:, cols]
        n_unknowns = basis.shape[1]
        if 2 * self.frequency_hz.shape[0] < n_unknowns:
            raise LscfError(f"{self.frequency_hz.shape[0]} lines cannot determine {n_unknowns} LSFD unknowns")
        system = np.vstack([basis.real, basis.imag])
        norms = np.linalg.norm(system, axis=0)
        norms[norms == 0] = 1.0
        rhs = np.vstack([self.H.real.T, self.H.imag.T])
        coef, *_ = np.linalg.lstsq(system / norms, rhs, rcond=None)
        coef = coef / norms[:, None]  # (n_unknowns, n_frf)
        k = kept.shape[0]
        residues = (coef[0 : 2 * k : 2] + 1j * coef[1 : 2 * k : 2]).T
        row = 2 * k
        lower = coef[row] if self.lower_residual else np.zeros(self.H.shape[0])
        row += int(self.lower_residual)
        upper = coef[row] if self.upper_residual else np.zeros(self.H.shape[0])
        return LsfdFit(residues, lower, upper, (basis @ coef).T, self.frequency_hz)

    def term(self, r: int, residue: np.ndarray) -> np.ndarray:
        """Pole ``r``'s own term ``(jw)^p (A / (jw - s) + A* / (jw - s*))`` for residues ``A``
        (shape ``(n_frf,)``) on the band: shape ``(n_frf, n_f)``."""
        residue = np.asarray(residue, dtype=np.complex128)
        return (self.basis[:, 2 * r][None, :] * residue.real[:, None]
                + self.basis[:, 2 * r + 1][None, :] * residue.imag[:, None])


def lsfd(
    frequency_hz: np.ndarray,
    frf: np.ndarray,
    poles: np.ndarray,
    *,
    f_min: float,
    f_max: float,
    kind: FrfKind = "accelerance",
    lower_residual: bool = True,
    upper_residual: bool = True,
) -> LsfdFit:
    """Least-squares frequency-domain residues with the poles fixed: :class:`LsfdProblem` with all
    poles (the parameters are its own).

    Returns
    -------
    LsfdFit
    """
    return LsfdProblem(frequency_hz, frf, poles, f_min=f_min, f_max=f_max, kind=kind, lower_residual=lower_residual,
                       upper_residual=upper_residual).fit()


#: Arc of the unit circle a window is mapped onto by :func:`zoom_orders` (a fraction of ``pi``
#: either side of ``z = 1``): half the circle. The basis ``z^k`` is periodic over the circle, so the
#: window's two ends must not meet (the whole circle would make them neighbours and the fit would
#: join the FRF's two ends), while an arc much shorter than the circle conditions the normal
#: equations as badly as the band normalisation does.
ZOOM_ARC = 0.5


def zoom_order_limit(n_lines: int) -> int:
    """The highest even order :func:`zoom_orders` determines on ``n_lines`` lines: complex coefficients,
    ``n`` free ones in the denominator and ``n + 1`` in each numerator, need ``n_lines >= 2 n + 1``
    on one FRF (the fewest FRFs a window may hold)."""
    return 2 * ((n_lines - 1) // 4)


def zoom_orders(frequency_hz, frf, *, f_min: float, f_max: float, max_order: int) -> list[OrderEstimate]:
    """LSCF poles of every even order up to ``max_order`` on a narrow window ``[f_min, f_max]``.

    The band normalisation of :class:`LscfEstimator` (``dt = 1 / (2 f_max)``) puts a window of a
    few tens of lines at 3 kHz on ``(f_max - f_min) / f_max`` of the half circle, where the normal
    equations lose rank at order 2 already. Here the window is centred first: with
    ``f_c = (f_min + f_max) / 2`` and ``dt = ZOOM_ARC / (2 (f_max - f_min) / 2)``,
    ``z = exp(j 2 pi (f - f_c) dt)`` spans ``+-ZOOM_ARC pi``. The shifted FRF has no conjugate
    symmetry, so the polynomials are complex (the reduced normal equations of the module docstring
    without ``Re``) and each root is one pole, ``s_r = j 2 pi f_c + ln(z_r) / dt``: an order ``n``
    holds ``n`` poles of the window. The poles are as measured (no window correction).
    Shapes: ``frequency_hz (n_f,)``, ``frf (n_frf, n_f)``.
    """
    f, H = _band(frequency_hz, frf, f_min, f_max)
    if max_order > zoom_order_limit(f.shape[0]):
        raise LscfError(f"max_order {max_order} is too high for {f.shape[0]} frequency lines in the window: complex "
                        f"coefficients need 2 n + 1 lines for order n on one FRF (at most {zoom_order_limit(f.shape[0])})")
    centre, half = 0.5 * (f_min + f_max), 0.5 * (f_max - f_min)
    dt = ZOOM_ARC / (2.0 * half)
    X = np.exp(2j * np.pi * (f - centre) * dt)[:, None] ** np.arange(max_order + 1)[None, :]
    R = X.conj().T @ X
    if _determined_order(R) < max_order:
        raise LscfError(f"the normal equations of the window [{f_min:g}, {f_max:g}] Hz exceed the condition number "
                        f"{NORMAL_EQUATIONS_COND_MAX:.0e} above order {_determined_order(R)} (max_order {max_order})")
    Y = H[:, :, None] * X[None, :, :]  # (n_frf, n_w, n + 1)
    S = -np.einsum("kj,okl->ojl", X.conj(), Y)
    T = np.einsum("okj,okl->ojl", Y.conj(), Y)
    out = []
    for order in range(2, max_order + 1, 2):
        m = order + 1
        Rm_S = np.linalg.solve(R[:m, :m], S[:, :m, :m].transpose(1, 0, 2).reshape(m, -1)).reshape(m, S.shape[0], m).transpose(1, 0, 2)
        M = np.sum(T[:, :m, :m] - np.conj(np.transpose(S[:, :m, :m], (0, 2, 1))) @ Rm_S, axis=0)
        alpha = np.empty(m, dtype=np.complex128)
        alpha[order] = 1.0
        alpha[:order] = _denominator(M, order, f"the window [{f_min:g}, {f_max:g}] Hz")
        beta = -(Rm_S @ alpha)  # (n_frf, m): the numerators
        out.append(_order_estimate(order, alpha, beta, lambda z: 2j * np.pi * centre + np.log(z) / dt, f_min, f_max))
    return out
