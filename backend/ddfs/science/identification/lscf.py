"""Least-squares complex-frequency (LSCF, PolyMAX-type) poles, stabilisation diagram, LSFD residues.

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
``sum_k c_k z_k^m``, so every model order reuses one set of sums. With ``alpha_n = 1``,
``alpha[:n] = -M[:n, :n]^-1 M[:n, n]``; the poles are the roots ``z_r`` of ``D`` mapped to the
continuous-time plane by ``s_r = ln(z_r) / dt``. Frequency and damping follow from
``s = -zeta w_n + j w_n sqrt(1 - zeta^2)``: ``f_n = |s| / (2 pi)``, ``zeta = -Re(s) / |s|``.

Mode shapes for the MAC stability check come from the numerators, ``N_o(z_r) / D'(z_r)`` (the
z-domain residue, proportional to the s-domain one by a factor common to all FRFs); the reported
shapes come from an LSFD fit with the selected poles fixed (:func:`lsfd`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
import scipy.cluster.hierarchy
import scipy.spatial.distance

FrfKind = Literal["receptance", "mobility", "accelerance"]
_POWER = {"receptance": 0, "mobility": 1, "accelerance": 2}


class LscfError(ValueError):
    """Invalid arguments for LSCF, stabilisation or LSFD."""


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


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion ``|a^H b|^2 / ((a^H a)(b^H b))`` of two shape vectors."""
    a = np.asarray(a, dtype=np.complex128).ravel()
    b = np.asarray(b, dtype=np.complex128).ravel()
    denominator = np.vdot(a, a).real * np.vdot(b, b).real
    return float(np.abs(np.vdot(a, b)) ** 2 / denominator) if denominator > 0 else 0.0


def mpc(shape: np.ndarray) -> float:
    """Modal phase collinearity: 1 for a real (normal) mode, 0 for a circular one.

    ``MPC = |sum phi_i^2|^2 / (sum |phi_i|^2)^2``, equal to the eigenvalue form
    ``((l1 - l2) / (l1 + l2))^2`` of the real/imaginary scatter matrix (Pappa et al. 1993).
    """
    phi = np.asarray(shape, dtype=np.complex128).ravel()
    total = np.sum(np.abs(phi) ** 2)
    return float(np.abs(np.sum(phi**2)) ** 2 / total**2) if total > 0 else 0.0


@dataclass(frozen=True)
class StabilityCriteria:
    """Thresholds of the stabilisation diagram and of the automatic pole selection.

    Attributes
    ----------
    frequency_tol : float
        Relative frequency change from the previous order for a pole to be stable in frequency.
    damping_tol : float
        Relative damping change for stability in damping.
    mac_min : float
        Minimum MAC with the previous order's pole for stability in shape.
    max_damping : float
        Poles with a damping ratio outside ``(0, max_damping)`` are never stable (not physical).
    cluster_distance : float
        Clustering threshold on ``|f_i - f_j| / min(f_i, f_j) + (1 - MAC_ij)``.
    min_cluster_fraction : float
        A cluster of fully stable poles is a mode when it holds poles from at least this fraction
        of the orders evaluated.
    """

    frequency_tol: float = 0.01
    damping_tol: float = 0.05
    mac_min: float = 0.98
    max_damping: float = 0.2
    cluster_distance: float = 0.01
    min_cluster_fraction: float = 0.3

    def __post_init__(self) -> None:
        for name in ("frequency_tol", "damping_tol", "max_damping", "cluster_distance"):
            if not getattr(self, name) > 0:
                raise LscfError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 <= self.mac_min <= 1:
            raise LscfError(f"mac_min must be in [0, 1], got {self.mac_min}")
        if not 0 < self.min_cluster_fraction <= 1:
            raise LscfError(f"min_cluster_fraction must be in (0, 1], got {self.min_cluster_fraction}")

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class OrderPoles:
    """Poles of one model order (upper half plane, stable, inside the band).

    Attributes
    ----------
    order : int
        Denominator degree.
    poles : numpy.ndarray
        Complex, shape ``(n_p,)``, rad/s, window-corrected when a window tau was given.
    shapes : numpy.ndarray
        Complex, shape ``(n_frf, n_p)``: z-domain residues, for MAC only.
    stable_frequency, stable_damping, stable_shape : numpy.ndarray
        Bool, shape ``(n_p,)``, against the nearest pole of the previous order.
    """

    order: int
    poles: np.ndarray
    shapes: np.ndarray
    stable_frequency: np.ndarray
    stable_damping: np.ndarray
    stable_shape: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        return self.stable_frequency & self.stable_damping & self.stable_shape


@dataclass(frozen=True)
class StabilisationDiagram:
    """All orders' poles with their stability flags, and the poles selected as modes.

    Attributes
    ----------
    orders : tuple of OrderPoles
    criteria : StabilityCriteria
    selected : tuple of (int, int)
        ``(index into orders, index into that order's poles)`` of each selected mode, by frequency.
    f_min_hz, f_max_hz : float
    window_tau_s : float or None
    """

    orders: tuple[OrderPoles, ...]
    criteria: StabilityCriteria
    selected: tuple[tuple[int, int], ...]
    f_min_hz: float
    f_max_hz: float
    window_tau_s: float | None

    def selected_poles(self) -> np.ndarray:
        return np.array([self.orders[i].poles[j] for i, j in self.selected], dtype=np.complex128)

    def to_dict(self) -> dict[str, Any]:
        """Data to draw the diagram: per order every pole with frequency, damping and flags."""
        orders = []
        for op in self.orders:
            f, z = pole_frequency_damping(op.poles)
            orders.append(
                {
                    "order": op.order,
                    "poles": [
                        {
                            "frequency_hz": float(f[k]),
                            "damping_ratio": float(z[k]),
                            "stable_frequency": bool(op.stable_frequency[k]),
                            "stable_damping": bool(op.stable_damping[k]),
                            "stable_shape": bool(op.stable_shape[k]),
                        }
                        for k in range(op.poles.shape[0])
                    ],
                }
            )
        selected = []
        for i, j in self.selected:
            f, z = pole_frequency_damping(self.orders[i].poles[j : j + 1])
            selected.append({"order": self.orders[i].order, "frequency_hz": float(f[0]), "damping_ratio": float(z[0])})
        return {
            "method": "lscf",
            "f_min_hz": self.f_min_hz,
            "f_max_hz": self.f_max_hz,
            "window_tau_s": self.window_tau_s,
            "criteria": self.criteria.to_dict(),
            "orders": orders,
            "selected": selected,
        }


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
    f, H = _band(frequency_hz, frf, f_min, f_max)
    if 2 * f.shape[0] < max_order + 1:
        raise LscfError(f"max_order {max_order} is too high for {f.shape[0]} frequency lines in the band")
    dt = 1.0 / (2.0 * f_max)
    z = np.exp(1j * 2 * np.pi * f * dt)
    n = max_order
    lags = np.arange(-n, n + 1)
    basis = z[:, None] ** lags[None, :]  # (n_f, 2n+1), basis[k, m + n] = z_k^m
    r_moments = basis.sum(axis=0).real  # R[i, j] = Re sum z^(j - i)
    s_moments = -(H @ basis).real  # (n_frf, 2n+1), S_o[i, j] = -Re sum H_o z^(j - i)
    t_moments = ((np.abs(H) ** 2).sum(axis=0) @ basis).real  # summed over FRFs
    idx = np.arange(n + 1)
    lag_matrix = idx[None, :] - idx[:, None] + n  # (i, j) -> index of lag j - i
    R_full = r_moments[lag_matrix]
    S_full = s_moments[:, lag_matrix]  # (n_frf, n+1, n+1)
    T_full = t_moments[lag_matrix]

    results = []
    for order in range(min_order + (min_order % 2), max_order + 1, 2):
        m = order + 1
        R = R_full[:m, :m]
        S = S_full[:, :m, :m]
        R_inv_S = np.linalg.solve(R, S.transpose(1, 0, 2).reshape(m, -1)).reshape(m, S.shape[0], m).transpose(1, 0, 2)
        M = T_full[:m, :m] - np.einsum("oji,ojk->ik", S, R_inv_S)
        alpha = np.empty(m)
        alpha[order] = 1.0
        alpha[:order] = np.linalg.solve(M[:order, :order], -M[:order, order])
        beta = -np.einsum("oij,j->oi", R_inv_S, alpha)  # numerators, (n_frf, m)
        roots = np.roots(alpha[::-1])
        s = np.log(roots.astype(np.complex128)) / dt
        s = remove_exponential_window(s, window_tau_s)
        fn, zeta = pole_frequency_damping(s)
        keep = (s.imag > 0) & (s.real < 0) & (fn >= f_min) & (fn <= f_max)
        roots, s = roots[keep], s[keep]
        order_sort = np.argsort(s.imag)
        roots, s = roots[order_sort], s[order_sort]
        d_prime = np.polyval(np.polyder(alpha[::-1]), roots)
        numer = np.array([np.polyval(b[::-1], roots) for b in beta]) if roots.size else np.zeros((beta.shape[0], 0))
        shapes = numer / d_prime[None, :] if roots.size else numer.astype(np.complex128)
        results.append((order, s, shapes))
    return results


def stabilisation_diagram(
    orders: list[tuple[int, np.ndarray, np.ndarray]],
    *,
    criteria: StabilityCriteria,
    f_min: float,
    f_max: float,
    n_modes: int | None = None,
    window_tau_s: float | None = None,
) -> StabilisationDiagram:
    """Stability flags per pole and automatic selection of the physical poles by clustering.

    A pole is stable in frequency / damping / shape when the nearest-frequency pole of the previous
    order lies within ``criteria.frequency_tol`` / ``damping_tol`` / ``mac_min``. Poles stable in all
    three with a damping ratio in ``(0, max_damping)`` are clustered (average linkage on
    ``|df| / f + 1 - MAC``); clusters spanning at least ``min_cluster_fraction`` of the orders are
    modes, represented by the member of median frequency. With ``n_modes`` the most populated
    clusters are kept (fewer if fewer clusters qualify).
    """
    entries: list[OrderPoles] = []
    previous: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    for order, poles, shapes in orders:
        fn, zeta = pole_frequency_damping(poles)
        n_p = poles.shape[0]
        sf = np.zeros(n_p, dtype=bool)
        sd = np.zeros(n_p, dtype=bool)
        ss = np.zeros(n_p, dtype=bool)
        if previous is not None and previous[0].size:
            pf, pz, pshapes = previous
            for k in range(n_p):
                j = int(np.argmin(np.abs(pf - fn[k])))
                sf[k] = abs(fn[k] - pf[j]) <= criteria.frequency_tol * pf[j]
                sd[k] = pz[j] > 0 and abs(zeta[k] - pz[j]) <= criteria.damping_tol * pz[j]
                ss[k] = mac(shapes[:, k], pshapes[:, j]) >= criteria.mac_min
        physical = (zeta > 0) & (zeta < criteria.max_damping)
        entries.append(OrderPoles(order, poles, shapes, sf & physical, sd & physical, ss & physical))
        previous = (fn, zeta, shapes)

    candidates = [(i, k) for i, op in enumerate(entries) for k in np.flatnonzero(op.stable)]
    selected: list[tuple[int, int]] = []
    if candidates:
        freq = np.array([pole_frequency_damping(entries[i].poles[k : k + 1])[0][0] for i, k in candidates])
        if len(candidates) == 1:
            labels = np.array([1])
        else:
            n_c = len(candidates)
            dist = np.zeros((n_c, n_c))
            for a in range(n_c):
                ia, ka = candidates[a]
                for b in range(a + 1, n_c):
                    ib, kb = candidates[b]
                    d = abs(freq[a] - freq[b]) / min(freq[a], freq[b])
                    if d < 10 * criteria.cluster_distance:  # MAC only matters for near poles
                        d += 1.0 - mac(entries[ia].shapes[:, ka], entries[ib].shapes[:, kb])
                    dist[a, b] = dist[b, a] = d
            tree = scipy.cluster.hierarchy.linkage(scipy.spatial.distance.squareform(dist, checks=False), "average")
            labels = scipy.cluster.hierarchy.fcluster(tree, criteria.cluster_distance, criterion="distance")
        clusters = []
        for label in np.unique(labels):
            members = np.flatnonzero(labels == label)
            n_orders = len({candidates[m][0] for m in members})
            if n_orders >= criteria.min_cluster_fraction * len(entries):
                ranked = members[np.argsort(freq[members])]
                clusters.append((n_orders, candidates[ranked[(ranked.size - 1) // 2]]))
        clusters.sort(key=lambda c: -c[0])
        if n_modes is not None:
            clusters = clusters[:n_modes]
        chosen = [c[1] for c in clusters]
        chosen.sort(key=lambda ik: entries[ik[0]].poles[ik[1]].imag)
        selected = [(int(i), int(k)) for i, k in chosen]
    return StabilisationDiagram(tuple(entries), criteria, tuple(selected), float(f_min), float(f_max), window_tau_s)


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
    """Least-squares frequency-domain residues with the poles fixed.

    Fits, per FRF, ``H(w) = (jw)^p [sum_r A_r / (jw - s_r) + A_r* / (jw - s_r*) + LR / (jw)^2 + UR]``
    with ``p`` = 0, 1, 2 for receptance, mobility, accelerance: one real linear least-squares
    problem shared by all FRFs (columns scaled to unit norm for conditioning).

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

    Returns
    -------
    LsfdFit
    """
    if kind not in _POWER:
        raise LscfError(f"kind must be one of {tuple(_POWER)}, got {kind!r}")
    f, H = _band(frequency_hz, frf, f_min, f_max)
    f_pos = f > 0
    f, H = f[f_pos], H[:, f_pos]  # the residual terms are singular at 0 Hz
    poles = np.asarray(poles, dtype=np.complex128).ravel()
    jw = 1j * 2 * np.pi * f
    factor = jw ** _POWER[kind]
    columns = []
    for s in poles:
        a = 1.0 / (jw - s)
        b = 1.0 / (jw - np.conj(s))
        columns.append((a + b) * factor)  # real part of A
        columns.append(1j * (a - b) * factor)  # imaginary part of A
    if lower_residual:
        columns.append(factor / jw**2)
    if upper_residual:
        columns.append(factor)
    basis = np.column_stack(columns)
    n_unknowns = basis.shape[1]
    if 2 * f.shape[0] < n_unknowns:
        raise LscfError(f"{f.shape[0]} lines cannot determine {n_unknowns} LSFD unknowns")
    system = np.vstack([basis.real, basis.imag])
    norms = np.linalg.norm(system, axis=0)
    rhs = np.vstack([H.real.T, H.imag.T])
    coef, *_ = np.linalg.lstsq(system / norms, rhs, rcond=None)
    coef = coef / norms[:, None]  # (n_unknowns, n_frf)
    n_m = poles.shape[0]
    residues = (coef[0 : 2 * n_m : 2] + 1j * coef[1 : 2 * n_m : 2]).T
    k = 2 * n_m
    lower = coef[k] if lower_residual else np.zeros(H.shape[0])
    k += int(lower_residual)
    upper = coef[k] if upper_residual else np.zeros(H.shape[0])
    return LsfdFit(residues, lower, upper, (basis @ coef).T, f)
