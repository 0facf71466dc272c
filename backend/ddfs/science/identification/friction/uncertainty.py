"""Standard errors and 95 % intervals of a friction fit: the loss functions' derivatives and
the covariance of the fitted parameters (classical for a linear loss, the M-estimator sandwich
for a robust one; see the package docstring)."""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from scipy import stats

from ddfs.science.errors import InvalidInput
from ddfs.science.friction_model import PARAMETER_NAMES

LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
# Eigenvalues of the scaled normal matrix below this fraction of the largest span its null space.
RANK_TOLERANCE = 1e-10


def loss_value(z: np.ndarray, loss: str) -> np.ndarray:
    """rho(z) of scipy's loss functions, z = (r / f_scale)^2."""
    if loss == "linear":
        return z
    if loss == "soft_l1":
        return 2.0 * (np.sqrt(1.0 + z) - 1.0)
    if loss == "huber":
        return np.where(z <= 1.0, z, 2.0 * np.sqrt(z) - 1.0)
    if loss == "cauchy":
        return np.log1p(z)
    if loss == "arctan":
        return np.arctan(z)
    raise InvalidInput(f"loss must be one of {LOSSES}, got {loss!r}")


def loss_derivatives(z: np.ndarray, loss: str) -> tuple[np.ndarray, np.ndarray]:
    """rho'(z), rho''(z) of scipy's loss functions, z = (r / f_scale)^2."""
    if loss == "linear":
        return np.ones_like(z), np.zeros_like(z)
    if loss == "soft_l1":
        root = np.sqrt(1.0 + z)
        return 1.0 / root, -0.5 / root**3
    if loss == "huber":
        inside = z <= 1.0
        safe = np.where(inside, 1.0, z)
        return np.where(inside, 1.0, safe**-0.5), np.where(inside, 0.0, -0.5 * safe**-1.5)
    if loss == "cauchy":
        return 1.0 / (1.0 + z), -1.0 / (1.0 + z) ** 2
    if loss == "arctan":
        return 1.0 / (1.0 + z**2), -2.0 * z / (1.0 + z**2) ** 2
    raise InvalidInput(f"loss must be one of {LOSSES}, got {loss!r}")


def free_covariance(jac: np.ndarray, r: np.ndarray, *, loss: str, f_scale: float | None,
                    free_names: Sequence[str]) -> tuple[np.ndarray, list[str]]:
    """Covariance of the free parameters in the fit's own coordinates (``ln v_s`` for ``v_s``).

    Parameters
    ----------
    jac : numpy.ndarray
        Shape (n, p): Jacobian of the weighted residuals at the solution, free columns only.
    r : numpy.ndarray
        Shape (n,): weighted residuals at the solution.
    loss, f_scale
        The final fit's loss and residual scale (N).
    free_names : sequence of str
        Names of the p free parameters, for the warnings.

    Returns
    -------
    covariance : numpy.ndarray
        Shape (p, p); ``s^2 (J^T J)^-1`` for the linear loss, the sandwich ``A^-1 B A^-1`` for a
        robust one. Rows and columns of parameters the data cannot determine (the null space of
        the scaled normal matrix) are ``inf``; everything ``inf`` without degrees of freedom.
    warnings : list of str
    """
    n, p = jac.shape
    dof = n - p
    warnings: list[str] = []
    cov_free = np.full((p, p), np.inf)
    if dof <= 0:
        return cov_free, [f"{n} points for {p} free parameters: no degrees of freedom left for errors"]
    if loss == "linear":
        a_matrix = jac.T @ jac
        b_matrix = a_matrix * float(r @ r) / dof
    else:
        z = (r / f_scale) ** 2
        rho1, rho2 = loss_derivatives(z, loss)
        psi = rho1 * r
        dpsi = rho1 + 2.0 * z * rho2
        a_matrix = jac.T @ (dpsi[:, None] * jac)
        eigenvalues = np.linalg.eigvalsh(a_matrix)
        if eigenvalues.min() < -1e-12 * max(float(eigenvalues.max()), 0.0):
            # Redescending losses can make A indefinite; IRLS weights keep it positive.
            a_matrix = jac.T @ (rho1[:, None] * jac)
            warnings.append("robust covariance used IRLS weights (loss curvature indefinite)")
        b_matrix = jac.T @ ((psi**2)[:, None] * jac) * n / dof
    scale = np.sqrt(np.diag(a_matrix))
    scale = np.where(scale > 0.0, scale, 1.0)
    eigval, eigvec = np.linalg.eigh(a_matrix / np.outer(scale, scale))
    keep = eigval > RANK_TOLERANCE * max(float(eigval.max()), 0.0)
    inv = (eigvec[:, keep] / eigval[keep]) @ eigvec[:, keep].T / np.outer(scale, scale)
    cov_free = inv @ b_matrix @ inv
    # Parameters carried by the null space are not determined at all.
    loading = np.sum(eigvec[:, ~keep] ** 2, axis=1)
    for k in np.flatnonzero(loading > 1e-2):
        cov_free[k, :] = cov_free[:, k] = np.inf
        warnings.append(f"{free_names[k]} is not identifiable from these points (Jacobian rank-deficient)")
    return cov_free, warnings


def parameter_errors(cov_free: np.ndarray, *, free: Sequence[int], theta: np.ndarray, fixed: Mapping[str, float],
                     dof: int) -> tuple[np.ndarray, dict[str, float], dict[str, tuple[float, float]]]:
    """Covariance, standard errors and 95 % intervals of ``(F_C, F_S, v_s, delta, F_v)``.

    ``theta`` holds ``(F_C, F_S, ln v_s, delta, F_v)``; ``v_s``'s standard error follows by the
    delta method, its interval is the exponential of the interval of ``ln v_s`` (asymmetric,
    positive). Intervals use Student's t with ``dof`` degrees of freedom.

    Returns
    -------
    covariance : numpy.ndarray
        Shape (5, 5); ``nan`` rows and columns for fixed parameters.
    stderr : dict
        ``nan`` fixed, ``inf`` undetermined.
    ci95 : dict
        ``(nan, nan)`` fixed, ``(-inf, inf)`` undetermined.
    """
    cov_theta = np.full((5, 5), np.nan)
    cov_theta[np.ix_(free, free)] = cov_free
    to_natural = np.ones(5)
    to_natural[2] = np.exp(theta[2])
    covariance = cov_theta * np.outer(to_natural, to_natural)
    t_value = float(stats.t.ppf(0.975, dof)) if dof > 0 else np.inf
    stderr: dict[str, float] = {}
    ci95: dict[str, tuple[float, float]] = {}
    for i, name in enumerate(PARAMETER_NAMES):
        if name in fixed:
            stderr[name], ci95[name] = np.nan, (np.nan, np.nan)
            continue
        se_theta = float(np.sqrt(cov_theta[i, i])) if np.isfinite(cov_theta[i, i]) else np.inf
        stderr[name] = se_theta * to_natural[i]
        if not np.isfinite(se_theta):
            ci95[name] = (-np.inf, np.inf)
        elif name == "v_s":
            with np.errstate(over="ignore"):
                ci95[name] = (float(np.exp(theta[2] - t_value * se_theta)), float(np.exp(theta[2] + t_value * se_theta)))
        else:
            ci95[name] = (theta[i] - t_value * se_theta, theta[i] + t_value * se_theta)
    return covariance, stderr, ci95
