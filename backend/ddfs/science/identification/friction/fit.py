"""Fitting eq. 20 to steady-state points: robust bounded least squares per side, a fixed or
free exponent, asymmetric fits, and both axes of a stacked record."""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping, Sequence

import numpy as np
from scipy import optimize, stats

from ...errors import InvalidInput
from ddfs.science.friction_model import PARAMETER_NAMES, PARAMETER_UNITS, StribeckParameters, friction_magnitude, friction_magnitude_jacobian

from .arguments import robust_sigma, vectors
from .model import AXIS_NAMES, FrictionAxesFit, FrictionFit
from .uncertainty import LOSSES, free_covariance, loss_value, parameter_errors

# Bounds of the shape exponent: below 0.1 or above 10 the Stribeck term is a step, not a curve.
_DELTA_BOUNDS = (0.1, 10.0)
# A free parameter whose standard error exceeds this fraction of its value is "not determined".
_MAX_RELATIVE_STDERR = 0.5


def _starting_points(speed: np.ndarray, y: np.ndarray, delta: float) -> list[np.ndarray]:
    """Starts ``(F_C, F_S, ln v_s, delta, F_v)`` from the data: Coulomb and viscous from a line
    through the faster half, static from the slowest points, several Stribeck velocities."""
    order = np.argsort(speed)
    u, f = speed[order], y[order]
    n = u.shape[0]
    fast = slice(n // 2, None)
    # Only the slope is used: the level comes from a median below, robust to outliers.
    slope = np.polyfit(u[fast], f[fast], 1)[0] if np.ptp(u[fast]) > 0.0 and n >= 4 else 0.0
    f_v = max(float(slope), 0.0)
    f_c = max(float(np.median(f[fast] - f_v * u[fast])), 1e-12)
    slow = slice(0, max(1, n // 10))
    f_s = max(float(np.median(f[slow] - f_v * u[slow])), 1e-12)
    excess = f - f_c - f_v * u
    candidates = [float(np.sqrt(u[0] * u[-1]))]
    if f_s > f_c:
        below = np.flatnonzero(excess < (f_s - f_c) / np.e)
        if below.size:
            candidates.insert(0, float(u[below[0]]))
    candidates += list(np.geomspace(u[0] / 3.0, u[-1], 5))
    return [np.array([f_c, f_s, np.log(v_s), delta, f_v]) for v_s in candidates]


class _SideProblem:
    """Eq. 20 on one side's points as the bounded least squares :func:`_fit_side` solves.

    The unknowns are ``theta = (F_C, F_S, ln v_s, delta, F_v)`` (``free`` indexes those fitted;
    the others keep their ``template`` values). Residuals are ``(y - g(u)) / sigma``, plus a
    vanishing ridge towards the data's own reading (the first start) that decides the directions
    the data leave flat (e.g. F_C vs F_S vs F_v when all runs share one speed), so an ill-posed
    fit stays at plain values instead of drifting to the bounds. Its weight makes a deviation of
    a whole force level cost as much as residuals of 1e-4 of the force level: the bias on
    identifiable parameters is of order 1e-8 relative.
    """

    def __init__(self, speed: np.ndarray, y: np.ndarray, sigma: np.ndarray, *, free: list[int], template: np.ndarray) -> None:
        self.speed, self.y, self.sigma, self.free, self.template = speed, y, sigma, free, template
        n = speed.shape[0]
        u_max = float(speed.max())
        # Upper bounds keep an ill-posed fit from wandering to absurd values: no friction component
        # is allowed to exceed ten times the largest force measured.
        force_cap = 10.0 * max(float(np.max(np.abs(y))), np.finfo(float).tiny)
        self.lower = np.array([0.0, 0.0, np.log(float(speed.min()) * 1e-3), _DELTA_BOUNDS[0], 0.0])
        self.upper = np.array([force_cap, force_cap, np.log(u_max * 1e2), _DELTA_BOUNDS[1], force_cap / u_max])
        self.level = float(np.median(np.abs(y / sigma)))
        ridge_scale = np.array([np.max(np.abs(y)), np.max(np.abs(y)), 1.0, 1.0, np.max(np.abs(y)) / u_max])
        self.ridge_weight = 1e-4 * np.sqrt(n) * self.level / ridge_scale[free]
        self.prior = template[free]

    def full(self, theta_free: np.ndarray) -> np.ndarray:
        theta = self.template.copy()
        theta[self.free] = theta_free
        return theta

    @staticmethod
    def params(theta: np.ndarray) -> StribeckParameters:
        return StribeckParameters(F_C=theta[0], F_S=theta[1], v_s=np.exp(theta[2]), delta=theta[3], F_v=theta[4])

    def residual(self, theta: np.ndarray) -> np.ndarray:
        return (self.y - friction_magnitude(self.speed, self.params(theta))) / self.sigma

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        jac = friction_magnitude_jacobian(self.speed, self.params(theta))
        jac[:, 2] *= np.exp(theta[2])  # d/d ln v_s
        return -jac / self.sigma[:, None]

    def objective(self, x: np.ndarray) -> np.ndarray:
        return np.concatenate((self.residual(self.full(x)), self.ridge_weight * (x - self.prior)))

    def objective_jac(self, x: np.ndarray) -> np.ndarray:
        return np.vstack((self.jacobian(self.full(x))[:, self.free], np.diag(self.ridge_weight)))

    def solve(self, x0: np.ndarray, **options: Any) -> optimize.OptimizeResult:
        lower, upper = self.lower[self.free], self.upper[self.free]
        x0 = np.clip(x0, lower, upper)
        x0 = np.where(x0 == lower, lower + 1e-9 * (1.0 + np.abs(lower)), x0)
        x0 = np.where(x0 == upper, upper - 1e-9 * (1.0 + np.abs(upper)), x0)
        return optimize.least_squares(self.objective, x0, jac=self.objective_jac, bounds=(lower, upper),
                                      x_scale="jac", method="trf", **options)


def _starts(speed: np.ndarray, y: np.ndarray, delta_start: float, fixed: Mapping[str, float]) -> list[np.ndarray]:
    """:func:`_starting_points` with the fixed parameters at their values."""
    starts = _starting_points(speed, y, delta_start)
    for start in starts:
        for i, name in enumerate(PARAMETER_NAMES):
            if name in fixed:
                start[i] = np.log(fixed[name]) if name == "v_s" else fixed[name]
    return starts


def _best_of_starts(problem: _SideProblem, starts: list[np.ndarray], *, loss: str,
                    f_scale: float | None) -> tuple[optimize.OptimizeResult, float | None]:
    """The least-cost plain least squares over the starts, then (a robust ``loss``) refined
    from it with ``f_scale`` (default: the robust scale of its residuals)."""
    result = None
    for start in starts:
        trial = problem.solve(start[problem.free])
        if result is None or trial.cost < result.cost:
            result = trial
    if loss != "linear":
        if f_scale is None:
            n = problem.speed.shape[0]
            f_scale = max(robust_sigma(result.fun[:n]), 1e-12 * max(1.0, problem.level))
        result = problem.solve(result.x, loss=loss, f_scale=f_scale)
    return result, f_scale


def _sampling_warnings(speed: np.ndarray, fitted: StribeckParameters, rmse: float, *, p: int,
                       fixed: Mapping[str, float]) -> list[str]:
    """What the velocities present can and cannot say about the fitted parameters."""
    n, u_min, u_max = speed.shape[0], float(speed.min()), float(speed.max())
    warnings = []
    if n < 3 * p:
        warnings.append(f"only {n} points for {p} free parameters: intervals are rough")
    levels = np.unique(np.round(np.log(speed) / np.log(1.01)))
    if levels.size < p:
        warnings.append(
            f"speeds take only {levels.size} distinct values (within 1 %) for {p} free parameters"
        )
    stribeck_free = "F_S" not in fixed or "v_s" not in fixed
    dip_at_slowest = abs(fitted.F_S - fitted.F_C) * float(
        np.exp(-((u_min / fitted.v_s) ** fitted.delta))
    )
    if stribeck_free and fitted.v_s < u_min:
        warnings.append(
            f"Stribeck velocity v_s = {fitted.v_s:.3g} m/s lies below the slowest run "
            f"({u_min:.3g} m/s): the Stribeck dip is not sampled, F_S and v_s are extrapolations"
        )
    elif stribeck_free and dip_at_slowest < 2.0 * rmse:
        warnings.append(
            f"the Stribeck term at the slowest run ({dip_at_slowest:.3g} N) is below twice the "
            f"residual RMS ({rmse:.3g} N): F_S and v_s are not determined by these speeds"
        )
    if "v_s" not in fixed and fitted.v_s > u_max:
        warnings.append(
            f"Stribeck velocity v_s = {fitted.v_s:.3g} m/s exceeds the fastest run "
            f"({u_max:.3g} m/s): the Coulomb level is not reached, F_C is an extrapolation"
        )
    if fitted.F_S < fitted.F_C:
        warnings.append("F_S < F_C: the data show no Stribeck dip (friction rises from rest)")
    return warnings


def _determinacy_warnings(problem: _SideProblem, theta: np.ndarray, fitted: StribeckParameters,
                          stderr: Mapping[str, float], ci95: Mapping[str, tuple[float, float]]) -> list[str]:
    """Free parameters that sit on a bound, or whose standard error exceeds
    :data:`_MAX_RELATIVE_STDERR` of their value."""
    warnings = []
    for i in problem.free:
        name = PARAMETER_NAMES[i]
        value = getattr(fitted, name)
        at_bound = any(
            np.isfinite(b) and abs(theta[i] - b) <= 1e-9 * (1.0 + abs(b)) for b in (problem.lower[i], problem.upper[i])
        )
        if at_bound:
            lo, hi = ci95.get(name, (np.nan, np.nan))
            unit = PARAMETER_UNITS[name]
            if np.isfinite(lo) and np.isfinite(hi) and hi - lo > abs(value):
                # F_v at 0 with an interval of +-2 N s/m: the data bound it from above only.
                warnings.append(
                    f"{name} sits on its bound ({value:.2g} {unit}) and its 95 % interval, {lo:.2g} to {hi:.2g} {unit}, "
                    f"is wider than its value: the data do not determine it (read it as at most {max(abs(lo), abs(hi)):.2g} {unit})"
                )
            else:
                warnings.append(f"{name} sits on its bound ({value:.3g} {unit}): its standard error is not valid")
        elif np.isfinite(stderr[name]) and stderr[name] > _MAX_RELATIVE_STDERR * abs(value):
            warnings.append(
                f"{name} is not determined by the data (standard error {stderr[name]:.2g} {PARAMETER_UNITS[name]} "
                f"against a value of {value:.2g} {PARAMETER_UNITS[name]})"
            )
    return warnings


def _fit_side(
    speed: np.ndarray,
    y: np.ndarray,
    sigma: np.ndarray,
    *,
    direction: str,
    fixed: Mapping[str, float],
    delta_start: float,
    loss: str,
    f_scale: float | None,
    notes: list[str],
) -> FrictionFit:
    """Fit ``g(u)`` to ``y = sign(v) F`` (both as magnitudes) for one data set: the problem
    (:class:`_SideProblem`), the best of several starts (:func:`_best_of_starts`), the
    covariance of the free parameters, and what the data cannot determine."""
    free = [i for i, name in enumerate(PARAMETER_NAMES) if name not in fixed]
    p = len(free)
    n = speed.shape[0]
    if n < p:
        raise InvalidInput(
            f"{n} points ({direction} velocities) cannot determine {p} free friction parameters"
        )
    starts = _starts(speed, y, delta_start, fixed)
    problem = _SideProblem(speed, y, sigma, free=free, template=starts[0].copy())
    result, f_scale = _best_of_starts(problem, starts, loss=loss, f_scale=f_scale)
    theta = problem.full(result.x)
    fitted = problem.params(theta)
    r = problem.residual(theta)
    jac = problem.jacobian(theta)[:, free]

    # covariance of the free parameters (theta space), then in natural units
    cov_free, notes_cov = free_covariance(jac, r, loss=loss, f_scale=f_scale, free_names=[PARAMETER_NAMES[i] for i in free])
    covariance, stderr, ci95 = parameter_errors(cov_free, free=free, theta=theta, fixed=fixed, dof=n - p)
    rmse = float(np.sqrt(np.mean((y - friction_magnitude(speed, fitted)) ** 2)))
    warnings = (list(notes) + notes_cov + _sampling_warnings(speed, fitted, rmse, p=p, fixed=fixed)
                + _determinacy_warnings(problem, theta, fitted, stderr, ci95))
    return FrictionFit(
        parameters=fitted, stderr=stderr, ci95=ci95, rmse=rmse, n_points=n,
        speed_min=float(speed.min()), speed_max=float(speed.max()), direction=direction, loss=loss,
        f_scale=float(f_scale) if f_scale is not None else float("nan"),
        fixed=tuple(name for name in PARAMETER_NAMES if name in fixed), warnings=tuple(warnings),
        covariance=covariance,
    )


def _reduced_fit(
    speed: np.ndarray, y: np.ndarray, sigma: np.ndarray, *, drop: Sequence[str],
    fixed: Mapping[str, float], notes: list[str], reason: str, **kwargs: Any,
) -> FrictionFit:
    """Fit without the parameters in ``drop`` (a subset of F_S, v_s, F_v), reported as not
    determined: F_S = F_C (no dip), v_s = slowest speed, F_v = 0."""
    # The Stribeck term is pushed far below the slowest run, so F_S drops out of the model.
    reduced = {**fixed, "v_s": 1e-3 * float(speed.min())}
    if "F_v" in drop:
        reduced["F_v"] = 0.0
    fit = _fit_side(speed, y, sigma, fixed=reduced, notes=notes + [reason], **kwargs)
    values = fit.parameters.to_dict()
    values.update(F_S=values["F_C"], v_s=float(speed.min()))
    if "F_v" in drop:
        values["F_v"] = 0.0
    stderr, ci95, covariance = dict(fit.stderr), dict(fit.ci95), fit.covariance.copy()
    for name in drop:
        stderr[name], ci95[name] = np.inf, (-np.inf, np.inf)
        k = PARAMETER_NAMES.index(name)
        covariance[k, :] = covariance[:, k] = np.inf
    # Keep the messages about what was actually fitted; the dropped terms have the reason.
    head = len(notes) + 1
    kept = fit.warnings[:head] + tuple(
        w for w in fit.warnings[head:]
        if not any(w.startswith(n) or f" {n} " in w for n in ("F_S", "v_s", "Stribeck"))
    )
    return replace(
        fit, parameters=StribeckParameters(**values), stderr=stderr, ci95=ci95,
        covariance=covariance, fixed=tuple(n for n in PARAMETER_NAMES if n in fixed), warnings=kept,
    )


def _fit_side_or_level(
    speed: np.ndarray, y: np.ndarray, sigma: np.ndarray, *, min_speed_ratio: float,
    fixed: Mapping[str, float], notes: list[str], **kwargs: Any,
) -> FrictionFit:
    """:func:`_fit_side` with two model reductions the data may force:

    - speeds spanning less than ``min_speed_ratio``: no speed dependence can be resolved, only a
      Coulomb level is fitted (a tribometer reciprocating at one speed);
    - a Stribeck dip that does not improve the fit significantly (F-test of the nested
      Coulomb + viscous model, 5 %): the dip is not identifiable from these speeds (typically
      ``v_s`` below the slowest run), and fitting it anyway trades a spurious dip against F_C and
      F_v. The Coulomb + viscous fit is returned, with the warning.
    """
    ratio = float(speed.max() / speed.min())
    if ratio < min_speed_ratio:
        drop = [name for name in ("F_S", "v_s", "F_v") if name not in fixed]
        if drop:
            reason = (
                f"speeds span only a factor {ratio:.3g} (< min_speed_ratio {min_speed_ratio:g}): "
                f"only a Coulomb level is identifiable; {', '.join(drop)} are not determined "
                "(reported as F_S = F_C, v_s = slowest speed, F_v = 0)"
            )
            return _reduced_fit(speed, y, sigma, drop=drop, fixed=fixed, notes=notes,
                                reason=reason, **kwargs)
    full = _fit_side(speed, y, sigma, fixed=fixed, notes=notes, **kwargs)
    stribeck = [name for name in ("F_S", "v_s", "delta") if name not in fixed]
    if "F_S" in fixed or "v_s" in fixed:
        return full
    p_full = len(PARAMETER_NAMES) - len(full.fixed)
    n = speed.shape[0]
    if n - p_full <= 0:
        return full
    # Both fits on the same loss and residual scale, so their deviances compare (for the linear
    # loss the deviance is the residual sum of squares and this is the classical F-test).
    probe_kwargs = {**kwargs, "f_scale": full.f_scale if np.isfinite(full.f_scale) else None}
    probe = _fit_side(speed, y, sigma, fixed={**fixed, "v_s": 1e-3 * float(speed.min())},
                      notes=[], **probe_kwargs)

    def deviance(params: StribeckParameters) -> float:
        r = (y - friction_magnitude(speed, params)) / sigma
        if full.loss == "linear":
            return float(r @ r)
        return float(np.sum(full.f_scale**2 * loss_value((r / full.f_scale) ** 2, full.loss)))

    rss_full, rss_probe = deviance(full.parameters), deviance(probe.parameters)
    extra = len(stribeck) - 1 if "delta" in stribeck else len(stribeck)
    statistic = max(rss_probe - rss_full, 0.0) / extra / max(rss_full / (n - p_full), 1e-300)
    p_value = float(stats.f.sf(statistic, extra, n - p_full))
    if p_value <= 0.05:
        return full
    reason = (
        f"the Stribeck dip does not improve the fit significantly (F-test p = {p_value:.2g}): "
        f"F_S and v_s are not identifiable from these speeds (slowest {float(speed.min()):.3g} m/s); "
        "Coulomb + viscous fit reported, F_S = F_C"
    )
    drop = [name for name in ("F_S", "v_s", "delta") if name not in fixed]
    reduced = _reduced_fit(speed, y, sigma, drop=[d for d in drop if d != "delta"],
                           fixed=fixed, notes=notes, reason=reason, **kwargs)
    if "delta" in drop:
        stderr = {**reduced.stderr, "delta": np.inf}
        ci95 = {**reduced.ci95, "delta": (-np.inf, np.inf)}
        return replace(reduced, stderr=stderr, ci95=ci95)
    return reduced


def fit_friction(
    velocity: Any,
    force: Any,
    *,
    delta: float | str = 2.0,
    asymmetric: bool = False,
    loss: str = "soft_l1",
    f_scale: float | None = None,
    sigma: Any = None,
    fixed: Mapping[str, float] | None = None,
    min_speed_ratio: float = 2.0,
) -> FrictionFit:
    """Fit eq. 20 (Stribeck + Coulomb + viscous) to steady-state friction points of one axis by
    bounded nonlinear least squares (``scipy.optimize.least_squares``, trust-region reflective)
    with a robust loss.

    Bounds: ``F_C, F_S, F_v >= 0``; ``v_s`` between 1e-3 times the slowest and 100 times the
    fastest speed (fitted as ``ln v_s``); free ``delta`` in [0.1, 10]. Starting values come from the
    data (line through the faster half, slowest points, several Stribeck velocities; the best
    linear-loss start seeds the robust fit, whose ``f_scale`` defaults to the MAD of those
    residuals). Zero-velocity points are dropped (eq. 20 holds for ``v != 0``), with a warning.

    Parameters
    ----------
    velocity : array_like, m/s, shape (n,)
    force : array_like, N, shape (n,)
        Friction (drive) force, same sign as the velocity.
    delta : float or "free"
        Fixed Stribeck exponent (default 2), or ``"free"`` to fit it.
    asymmetric : bool
        Fit separate parameter sets to ``v > 0`` and ``v < 0``; see :meth:`FrictionFit.to_dict`.
    loss : {"soft_l1", "linear", "huber", "cauchy", "arctan"}
    f_scale : float, optional
        Residual scale of the robust loss, N (in ``sigma`` units when ``sigma`` is given).
    sigma : array_like, optional, shape (n,)
        Relative per-point standard deviations (e.g. plateau std / sqrt(n)); the covariance is
        scaled by the residual variance, so only their ratios matter.
    fixed : mapping, optional
        Further parameters to hold, e.g. ``{"F_v": 0.0}``.
    min_speed_ratio : float
        When the fastest speed of a data set is less than this many times its slowest, no speed
        dependence can be resolved: only the Coulomb level is fitted and ``F_S``, ``v_s``, ``F_v``
        are reported as not determined, with a warning.

    Returns
    -------
    FrictionFit
    """
    arrays = vectors(velocity=velocity, force=force)
    v, f = arrays["velocity"], arrays["force"]
    if v.shape[0] == 0:
        raise InvalidInput("no friction points given")
    fixed, delta_start = _checked_options(delta=delta, loss=loss, f_scale=f_scale, fixed=fixed, min_speed_ratio=min_speed_ratio)
    s = np.ones_like(v) if sigma is None else _checked_sigma(v, sigma)
    v, f, s, notes = _sliding_points(v, f, s)
    return _fit_directions(v, f, s, notes, asymmetric=asymmetric, fixed=fixed, delta_start=delta_start, loss=loss,
                           f_scale=f_scale, min_speed_ratio=min_speed_ratio)


def _checked_sigma(v: np.ndarray, sigma: Any) -> np.ndarray:
    """The per-point standard deviations as an array of ``v``'s shape, all > 0."""
    s = vectors(velocity=v, sigma=sigma)["sigma"]
    if np.any(s <= 0.0):
        raise InvalidInput("sigma must be > 0 everywhere")
    return s


def _fit_directions(v: np.ndarray, f: np.ndarray, s: np.ndarray, notes: list[str], *, asymmetric: bool,
                    **kwargs: Any) -> FrictionFit:
    """Eq. 20 fitted to both directions at once (``asymmetric=False``: ``|v|`` and the force
    along the motion), or to ``v > 0`` and ``v < 0`` apart, the negative side's fit kept as
    ``negative``; a direction with no points is said so in the warnings."""

    def side(mask: np.ndarray, direction: str, extra: list[str]) -> FrictionFit:
        return _fit_side_or_level(
            np.abs(v[mask]), np.sign(v[mask]) * f[mask], s[mask], direction=direction,
            notes=extra, **kwargs,
        )

    positive, negative = v > 0.0, v < 0.0
    if not asymmetric:
        extra = list(notes)
        if not np.any(negative) or not np.any(positive):
            sign = "positive" if np.any(positive) else "negative"
            extra.append(f"all velocities are {sign}: the other direction is assumed symmetric")
        return side(np.ones_like(v, dtype=bool), "both", extra)
    if not np.any(negative) or not np.any(positive):
        present = "positive" if np.any(positive) else "negative"
        missing = "negative" if present == "positive" else "positive"
        return side(np.ones_like(v, dtype=bool), present, notes + [
            f"asymmetric fit asked for but no {missing} velocities: "
            f"the {missing}-direction parameters cannot be identified"
        ])
    fit_positive = side(positive, "positive", list(notes))
    fit_negative = side(negative, "negative", [])
    return FrictionFit(**{**fit_positive.__dict__, "negative": fit_negative})


def _checked_options(*, delta: float | str, loss: str, f_scale: float | None, fixed: Mapping[str, float] | None,
                     min_speed_ratio: float) -> tuple[dict[str, float], float]:
    """:func:`fit_friction`'s options checked: the parameters held (``delta`` among them unless
    it is ``"free"``) and the exponent the fit starts from."""
    if loss not in LOSSES:
        raise InvalidInput(f"loss must be one of {LOSSES}, got {loss!r}")
    if f_scale is not None and not f_scale > 0.0:
        raise InvalidInput(f"f_scale must be > 0, got {f_scale!r}")
    if not min_speed_ratio >= 1.0:
        raise InvalidInput(f"min_speed_ratio must be >= 1, got {min_speed_ratio!r}")
    fixed = dict(fixed or {})
    unknown = sorted(set(fixed) - set(PARAMETER_NAMES))
    if unknown:
        raise InvalidInput(f"fixed names unknown parameters {unknown}; known: {PARAMETER_NAMES}")
    if isinstance(delta, str):
        if delta != "free":
            raise InvalidInput(f"delta must be a number or 'free', got {delta!r}")
        if "delta" in fixed:
            raise InvalidInput("delta='free' contradicts fixed['delta']")
        delta_start = 2.0
    else:
        delta = float(delta)
        if not _DELTA_BOUNDS[0] <= delta <= _DELTA_BOUNDS[1]:
            raise InvalidInput(f"delta must lie in {_DELTA_BOUNDS} or be 'free', got {delta!r}")
        fixed.setdefault("delta", delta)
        delta_start = fixed["delta"]
    StribeckParameters(**{**dict(F_C=0.0, F_S=0.0, v_s=1.0, delta=2.0, F_v=0.0), **fixed})
    return fixed, delta_start


def _sliding_points(v: np.ndarray, f: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """The points eq. 20 describes, and notes on those dropped: zero velocity (eq. 20 needs
    v != 0) and force against the motion (pre-sliding just after a reversal)."""
    moving = v != 0.0
    notes: list[str] = []
    if not np.all(moving):
        notes.append(f"{int(np.count_nonzero(~moving))} zero-velocity points dropped (eq. 20 needs v != 0)")
    if not np.any(moving):
        raise InvalidInput("all velocities are zero: friction cannot be identified")
    v, f, s = v[moving], f[moving], s[moving]
    # Sliding friction opposes the motion: with F_C, F_S, F_v >= 0, eq. 20 cannot produce a force
    # of the other sign. Such points are pre-sliding just after a reversal (or a sign error).
    aiding = v * f <= 0.0
    if np.count_nonzero(aiding) > 0.5 * v.shape[0]:
        raise InvalidInput(
            f"{int(np.count_nonzero(aiding))} of {v.shape[0]} points have force and velocity of "
            "opposite sign: the force channel's sign convention is probably reversed"
        )
    if np.any(aiding):
        notes.append(
            f"{int(np.count_nonzero(aiding))} points with force not of the velocity's sign dropped "
            "(pre-sliding after a reversal: outside eq. 20)"
        )
        v, f, s = v[~aiding], f[~aiding], s[~aiding]
    return v, f, s, notes


def axis_masks(axis: np.ndarray, names: Sequence[str]) -> dict[str, np.ndarray]:
    """Boolean masks per axis name of an ``axis`` channel (1.0 = y1, 2.0 = y2).

    Raises
    ------
    ValueError
        For codes other than 1.0 and 2.0, unknown names, or a requested axis without samples.
    """
    codes = np.unique(axis)
    unknown = [float(c) for c in codes if float(c) not in AXIS_NAMES]
    if unknown:
        raise InvalidInput(f"axis channel holds codes {unknown}; expected 1.0 (y1) or 2.0 (y2)")
    by_name = {name: code for code, name in AXIS_NAMES.items()}
    masks = {}
    for name in names:
        if name not in by_name:
            raise InvalidInput(f"unknown axis {name!r}; known: {sorted(by_name)}")
        mask = axis == by_name[name]
        if not np.any(mask):
            raise InvalidInput(f"no data for axis {name!r} (axis code {by_name[name]})")
        masks[name] = mask
    return masks


def fit_friction_axes(
    axis: Any,
    velocity: Any,
    force: Any,
    *,
    axes: Sequence[str] = ("y1", "y2"),
    **kwargs: Any,
) -> FrictionAxesFit:
    """:func:`fit_friction` per axis on stacked steady-state points.

    Parameters
    ----------
    axis : array_like, shape (n,)
        1.0 for y1, 2.0 for y2.
    velocity : array_like, m/s, shape (n,)
    force : array_like, N, shape (n,)
    axes : sequence of str
        Axes to fit; each must have data.
    **kwargs
        Passed to :func:`fit_friction` (``delta``, ``asymmetric``, ``loss``, ...); a ``sigma``
        array is split per axis like the data.

    Returns
    -------
    FrictionAxesFit
    """
    arrays = vectors(axis=axis, velocity=velocity, force=force)
    sigma = kwargs.pop("sigma", None)
    if sigma is not None:
        sigma = vectors(axis=arrays["axis"], sigma=sigma)["sigma"]
    masks = axis_masks(arrays["axis"], axes)
    fits = {
        name: fit_friction(
            arrays["velocity"][mask], arrays["force"][mask],
            sigma=None if sigma is None else sigma[mask], **kwargs,
        )
        for name, mask in masks.items()
    }
    return FrictionAxesFit(axes=fits)
