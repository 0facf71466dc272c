"""Friction identification of the feed axes from constant-velocity runs (paper eq. 20, Fig. 7,
Table 1).

The pipeline a test-bench engineer follows:

1. runs that log position only -> :func:`velocity_from_position` (local polynomial derivative);
2. raw constant-velocity runs -> :func:`extract_plateaus` (one steady-state ``(v, F)`` point per run);
3. steady-state points of one axis -> :func:`fit_friction`; of both axes, stacked with an ``axis``
   channel (1.0 = y1, 2.0 = y2) -> :func:`fit_friction_axes`.

The model and its analytic Jacobian live in :mod:`ddfs.science.friction_model` (signed force
``F(v) = sign(v) [F_C + (F_S - F_C) exp(-|v/v_s|^delta)] + F_v v``; see there for how the viscous
term combines with ``sign(v)``). Because ``F`` is odd, a symmetric fit is a fit of the magnitude
``g(|v|)`` to ``sign(v) F``: the residuals are identical up to sign.

Uncertainty. With ``loss="linear"`` the covariance is the classical ``s^2 (J^T J)^-1`` (as
``scipy.optimize.curve_fit``). With a robust loss, ``s^2 (J^T J)^-1`` would be wrong (it ignores the
down-weighting), so the M-estimator sandwich ``A^-1 B A^-1`` is used, ``A = J^T diag(psi') J``,
``B = n/(n-p) J^T diag(psi^2) J``, ``psi`` the loss's influence function. Both assume independent
residuals: samples of one raw run are not independent, which is why fitting plateau means
(one point per run) gives the more honest intervals. Intervals use Student's t with ``n - p``
degrees of freedom; ``v_s`` is fitted as ``ln v_s`` so its interval is asymmetric and positive.
A parameter the data cannot determine gets a non-finite standard error (``None`` in ``to_dict``)
and a warning naming the reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

import numpy as np
from scipy import ndimage, optimize, signal, stats

from ddfs.science.friction_model import (
    PARAMETER_NAMES,
    StribeckParameters,
    friction_force,
    friction_magnitude,
    friction_magnitude_jacobian,
)

__all__ = [
    "AXIS_NAMES",
    "FrictionAxesFit",
    "FrictionFit",
    "Plateaus",
    "extract_plateaus",
    "find_constant_segments",
    "fit_friction",
    "fit_friction_axes",
    "velocity_from_position",
]

#: Codes of the ``axis`` channel of friction and acceleration runs (CONTRIBUTING.md).
AXIS_NAMES: dict[float, str] = {1.0: "y1", 2.0: "y2"}

_LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
# Bounds of the shape exponent: below 0.1 or above 10 the Stribeck term is a step, not a curve.
_DELTA_BOUNDS = (0.1, 10.0)
# A free parameter whose standard error exceeds this fraction of its value is "not determined".
_MAX_RELATIVE_STDERR = 0.5
# Eigenvalues of the scaled normal matrix below this fraction of the largest span its null space.
_RANK_TOLERANCE = 1e-10


# --------------------------------------------------------------------------------------------
# argument checks


def _vector(name: str, values: Any) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        bad = int(np.count_nonzero(~np.isfinite(array)))
        raise ValueError(f"{name} contains {bad} NaN or infinite values")
    return array


def _vectors(**named: Any) -> dict[str, np.ndarray]:
    arrays = {name: _vector(name, values) for name, values in named.items()}
    lengths = {name: a.shape[0] for name, a in arrays.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"arrays must have the same length, got {lengths}")
    return arrays


def _check_time(time: np.ndarray) -> None:
    if time.shape[0] >= 2 and not np.all(np.diff(time) > 0.0):
        raise ValueError("time must be strictly increasing")


def _odd_window(name: str, window: int, n: int) -> int:
    window = int(window)
    if window < 3 or window % 2 == 0:
        raise ValueError(f"{name} must be an odd integer >= 3, got {window!r}")
    if window > n:
        raise ValueError(f"{name}={window} is longer than the record ({n} samples)")
    return window


# --------------------------------------------------------------------------------------------
# derivative of position


def velocity_from_position(
    time: Any, position: Any, *, window: int = 11, polyorder: int = 2
) -> np.ndarray:
    """Velocity from a position record by a local least-squares polynomial (Savitzky-Golay).

    Each sample's velocity is the slope at that sample of a degree-``polyorder`` polynomial fitted
    to the ``window`` samples around it (windows shift inwards at the ends, so no padding is
    invented). On uniform sampling this is :func:`scipy.signal.savgol_filter` with ``deriv=1``; on
    non-uniform time stamps (loggers drop samples) the same fit is done on the actual times. For
    white position noise sigma_x, a degree-2 window of N samples at step dt leaves a velocity noise
    of about ``sigma_x sqrt(12 / (N (N^2 - 1))) / dt``, and smears steps in velocity over N samples.

    Parameters
    ----------
    time : array_like, s, shape (n,)
        Strictly increasing.
    position : array_like, m, shape (n,)
    window : int
        Odd number of samples per local fit (>= polyorder + 2).
    polyorder : int
        Polynomial degree (>= 1).

    Returns
    -------
    numpy.ndarray, m/s, shape (n,)
    """
    arrays = _vectors(time=time, position=position)
    t, x = arrays["time"], arrays["position"]
    _check_time(t)
    n = t.shape[0]
    window = _odd_window("window", window, n)
    if not 1 <= int(polyorder) <= window - 2:
        raise ValueError(f"polyorder must be in [1, window - 2] = [1, {window - 2}], got {polyorder!r}")
    polyorder = int(polyorder)
    steps = np.diff(t)
    dt = float(np.median(steps))
    if np.max(np.abs(steps - dt)) <= 1e-6 * dt:
        return signal.savgol_filter(x, window, polyorder, deriv=1, delta=dt, mode="interp")
    # Non-uniform: one small least-squares problem per sample, solved as a batch.
    half = window // 2
    starts = np.clip(np.arange(n) - half, 0, n - window)
    index = starts[:, None] + np.arange(window)[None, :]
    tau = (t[index] - t[:, None]) / dt  # scaled for conditioning
    vander = tau[..., None] ** np.arange(polyorder + 1)  # (n, window, polyorder+1)
    normal = np.einsum("nwi,nwj->nij", vander, vander)
    rhs = np.einsum("nwi,nw->ni", vander, x[index] - x[:, None])
    coefficients = np.linalg.solve(normal, rhs[..., None])[..., 0]
    return coefficients[:, 1] / dt


# --------------------------------------------------------------------------------------------
# constant-level segments and plateaus


def _robust_sigma(values: np.ndarray) -> float:
    if values.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(values - np.median(values))))


def _is_ramp(values: np.ndarray, tolerance: float) -> bool:
    """A slow ramp cut into tolerance-sized pieces is no plateau: its fitted trend across the piece
    takes up most of the tolerance, while a noisy plateau's stays far below it."""
    if values.shape[0] < 3:
        return False
    slope = np.polyfit(np.arange(values.shape[0], dtype=np.float64), values, 1)[0]
    return abs(slope) * values.shape[0] > 0.5 * tolerance


def find_constant_segments(
    values: Any,
    *,
    window: int = 11,
    rel_tolerance: float = 0.05,
    abs_tolerance: float | None = None,
    min_samples: int = 20,
) -> list[tuple[int, int]]:
    """Index ranges where a signal stays at a constant level (velocity plateaus of friction runs,
    constant-acceleration phases of mass runs).

    The signal is median-filtered over ``window`` samples (robust to spikes and noise); a sample is
    steady when the filtered signal varies by at most ``tol = rel_tolerance |level| + abs_tolerance``
    over the centred window, which also drops about ``window / 2`` samples at each transition. Runs
    of steady samples are then cut wherever the level drifts by more than ``tol`` from the run's
    start, and pieces whose linear trend spans more than half the tolerance are dropped, so a
    slow ramp is taken neither for one plateau nor for several.

    Parameters
    ----------
    values : array_like, shape (n,)
    window : int
        Odd filter and steadiness window, samples.
    rel_tolerance : float
        Allowed variation relative to the level.
    abs_tolerance : float, optional
        Allowed absolute variation (signal units); default 3 times a robust estimate of the
        sample-to-sample noise (MAD of first differences / sqrt 2).
    min_samples : int
        Shortest segment kept.

    Returns
    -------
    list of (start, stop)
        Half-open index ranges in increasing order.
    """
    x = _vector("values", values)
    n = x.shape[0]
    window = _odd_window("window", window, n)
    if rel_tolerance < 0.0:
        raise ValueError(f"rel_tolerance must be >= 0, got {rel_tolerance!r}")
    if int(min_samples) < 1:
        raise ValueError(f"min_samples must be >= 1, got {min_samples!r}")
    if abs_tolerance is None:
        abs_tolerance = 3.0 * _robust_sigma(np.diff(x)) / np.sqrt(2.0)
    elif abs_tolerance < 0.0:
        raise ValueError(f"abs_tolerance must be >= 0, got {abs_tolerance!r}")
    smooth = ndimage.median_filter(x, size=window, mode="nearest")
    spread = ndimage.maximum_filter1d(smooth, window, mode="nearest") - ndimage.minimum_filter1d(
        smooth, window, mode="nearest"
    )
    tolerance = rel_tolerance * np.abs(smooth) + abs_tolerance
    steady = spread <= tolerance
    edges = np.flatnonzero(np.diff(np.concatenate(([0], steady.astype(np.int8), [0]))))
    segments: list[tuple[int, int]] = []
    for run_start, run_stop in zip(edges[0::2], edges[1::2]):
        start = int(run_start)
        while start < run_stop:
            reference = float(np.median(smooth[start : min(start + window, run_stop)]))
            limit = rel_tolerance * abs(reference) + abs_tolerance
            outside = np.flatnonzero(np.abs(smooth[start:run_stop] - reference) > limit)
            stop = start + int(outside[0]) if outside.size else int(run_stop)
            if stop - start >= min_samples and not _is_ramp(smooth[start:stop], limit):
                segments.append((start, stop))
            start = max(stop, start + 1)
    return segments


@dataclass(frozen=True, eq=False)
class Plateaus:
    """Steady-state points of constant-velocity runs, one per plateau.

    Attributes
    ----------
    velocity, velocity_std : numpy.ndarray, m/s, shape (k,)
        Mean and standard deviation of the velocity over the retained samples.
    force, force_std : numpy.ndarray, N, shape (k,)
        Mean and standard deviation of the force over the retained samples.
    n_samples : numpy.ndarray of int, shape (k,)
        Samples averaged per plateau.
    t_start, t_end : numpy.ndarray, s, shape (k,)
        Time span of the retained samples.
    n_rejected : int
        Constant-velocity segments dropped because the force never settled within them.
    """

    velocity: np.ndarray
    velocity_std: np.ndarray
    force: np.ndarray
    force_std: np.ndarray
    n_samples: np.ndarray
    t_start: np.ndarray
    t_end: np.ndarray
    n_rejected: int = 0

    def __len__(self) -> int:
        return int(self.velocity.shape[0])

    def to_dict(self) -> dict[str, Any]:
        return {
            "velocity": self.velocity.tolist(),
            "velocity_std": self.velocity_std.tolist(),
            "force": self.force.tolist(),
            "force_std": self.force_std.tolist(),
            "n_samples": [int(k) for k in self.n_samples],
            "t_start": self.t_start.tolist(),
            "t_end": self.t_end.tolist(),
            "n_rejected": int(self.n_rejected),
        }


def _settled_span(force: np.ndarray, window: int, rel_tolerance: float) -> tuple[int, int] | None:
    """Offsets ``(start, stop)`` of the settled part of a plateau's force, or None.

    Settled: the longest stretch where the median-filtered force stays in a band around the
    median of the plateau's second half (this cuts the breakaway peak, pre-sliding and controller
    settling at the start and the onset of braking at the end), provided that stretch shows no
    trend larger than the band (a force still ramping through a short stroke is not steady
    state). The band is ``rel_tolerance |level|`` or three robust standard deviations of the
    second half's noise, whichever is larger, so measurement noise alone never rejects a plateau.
    """
    n = force.shape[0]
    size = max(1, min(window, n if n % 2 else n - 1))
    smooth = ndimage.median_filter(force, size=size, mode="nearest")
    tail = force[n // 2 :]
    level = float(np.median(tail))
    noise = 3.0 * _robust_sigma(tail - ndimage.median_filter(tail, size=min(size, tail.shape[0])))
    band = max(rel_tolerance * abs(level), noise)
    inside = np.abs(smooth - level) <= band
    edges = np.flatnonzero(np.diff(np.concatenate(([0], inside.astype(np.int8), [0]))))
    if edges.size == 0:
        return None
    lengths = edges[1::2] - edges[0::2]
    k = int(np.argmax(lengths))
    start, stop = int(edges[2 * k]), int(edges[2 * k + 1])
    kept = force[start:stop]
    if kept.shape[0] >= 3:
        slope = np.polyfit(np.arange(kept.shape[0], dtype=np.float64), kept, 1)[0]
        if abs(slope) * kept.shape[0] > band:
            return None
    return start, stop


def extract_plateaus(
    time: Any,
    velocity: Any,
    force: Any,
    *,
    window: int = 11,
    rel_tolerance: float = 0.05,
    abs_tolerance: float | None = None,
    min_samples: int = 20,
    min_speed: float = 0.0,
    settle_force: bool = True,
    force_rel_tolerance: float = 0.02,
) -> Plateaus:
    """Steady-state ``(velocity, force)`` points from raw constant-velocity runs (the runs of
    Section 2.2 at 5 mm/s ... 14 m/min; Fig. 7's points).

    Velocity plateaus are found with :func:`find_constant_segments` (which drops the acceleration
    transients at both ends); standstill segments (``|v| <= max(min_speed, abs tolerance)``) are
    dropped. With ``settle_force`` the leading part of a plateau whose force has not yet reached
    its final level (pre-sliding, breakaway peak, controller settling) is dropped too, and a
    plateau whose force keeps drifting is rejected; a plateau left with fewer than
    ``min_samples`` samples is rejected as well. Rejections are counted.

    Parameters
    ----------
    time : array_like, s, shape (n,)
        Strictly increasing.
    velocity : array_like, m/s, shape (n,)
    force : array_like, N, shape (n,)
        Drive force (or measured friction force), same sign convention as the velocity.
    window, rel_tolerance, abs_tolerance, min_samples
        Plateau detection, see :func:`find_constant_segments`.
    min_speed : float, m/s
        Plateaus slower than this are dropped.
    settle_force : bool
        Drop the unsettled leading part of each plateau's force.
    force_rel_tolerance : float
        Band (relative to the final force level) the settled force must stay in.

    Returns
    -------
    Plateaus
    """
    arrays = _vectors(time=time, velocity=velocity, force=force)
    t, v, f = arrays["time"], arrays["velocity"], arrays["force"]
    _check_time(t)
    if min_speed < 0.0:
        raise ValueError(f"min_speed must be >= 0 m/s, got {min_speed!r}")
    if abs_tolerance is None:
        abs_tolerance = 3.0 * _robust_sigma(np.diff(v)) / np.sqrt(2.0)
    segments = find_constant_segments(
        v, window=window, rel_tolerance=rel_tolerance, abs_tolerance=abs_tolerance,
        min_samples=min_samples,
    )
    rows: list[tuple[float, ...]] = []
    rejected = 0
    for start, stop in segments:
        if abs(float(np.median(v[start:stop]))) <= max(min_speed, abs_tolerance):
            continue
        if settle_force:
            settled = _settled_span(f[start:stop], window, force_rel_tolerance)
            start, stop = (stop, stop) if settled is None else (start + settled[0], start + settled[1])
        if stop - start < min_samples:
            rejected += 1
            continue
        seg = slice(start, stop)
        rows.append((
            float(np.mean(v[seg])), float(np.std(v[seg], ddof=1)),
            float(np.mean(f[seg])), float(np.std(f[seg], ddof=1)),
            float(stop - start), float(t[start]), float(t[stop - 1]),
        ))
    table = np.array(rows, dtype=np.float64).reshape(-1, 7)
    return Plateaus(
        velocity=table[:, 0], velocity_std=table[:, 1], force=table[:, 2], force_std=table[:, 3],
        n_samples=table[:, 4].astype(np.int64), t_start=table[:, 5], t_end=table[:, 6],
        n_rejected=rejected,
    )


# --------------------------------------------------------------------------------------------
# the fit


def _loss_value(z: np.ndarray, loss: str) -> np.ndarray:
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
    raise ValueError(f"loss must be one of {_LOSSES}, got {loss!r}")


def _loss_derivatives(z: np.ndarray, loss: str) -> tuple[np.ndarray, np.ndarray]:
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
    raise ValueError(f"loss must be one of {_LOSSES}, got {loss!r}")


@dataclass(frozen=True, eq=False)
class FrictionFit:
    """Eq. 20 fitted to one axis (one direction when asymmetric).

    Attributes
    ----------
    parameters : StribeckParameters
        Fitted (and fixed) values, SI.
    stderr : dict
        Standard error per parameter name; ``nan`` for a fixed parameter, ``inf`` where the data
        cannot determine it.
    ci95 : dict
        95 % interval ``(low, high)`` per parameter (``(nan, nan)`` fixed, ``(-inf, inf)``
        undetermined).
    rmse : float, N
        Root-mean-square residual (unweighted, all points, outliers included).
    n_points : int
        Points used (zero-velocity points are excluded: eq. 20 holds for ``v != 0``).
    speed_min, speed_max : float, m/s
        Range of ``|v|`` the fit saw; the model is an extrapolation outside it.
    direction : str
        ``"both"`` (symmetric fit), ``"positive"`` or ``"negative"``.
    loss : str
        Loss of the final fit; ``f_scale`` its residual scale, N.
    fixed : tuple of str
        Parameters held at given values.
    warnings : tuple of str
        What the data do not support; read before trusting a number.
    covariance : numpy.ndarray, shape (5, 5)
        Covariance of ``(F_C, F_S, v_s, delta, F_v)`` (delta method for ``v_s``); ``nan`` rows and
        columns for fixed parameters.
    negative : FrictionFit or None
        With an asymmetric fit, the negative-velocity set (``self`` then holds the positive one).
    """

    parameters: StribeckParameters
    stderr: Mapping[str, float]
    ci95: Mapping[str, tuple[float, float]]
    rmse: float
    n_points: int
    speed_min: float
    speed_max: float
    direction: str
    loss: str
    f_scale: float
    fixed: tuple[str, ...]
    warnings: tuple[str, ...]
    covariance: np.ndarray = field(repr=False)
    negative: "FrictionFit | None" = None

    @property
    def asymmetric(self) -> bool:
        return self.negative is not None

    def force(self, velocity: Any) -> np.ndarray:
        """Signed friction force predicted at ``velocity`` (m/s) -> N; uses the negative set for
        ``v < 0`` when the fit is asymmetric."""
        v = np.asarray(velocity, dtype=np.float64)
        if self.negative is None:
            return friction_force(v, self.parameters)
        return np.where(
            v < 0.0, friction_force(v, self.negative.parameters), friction_force(v, self.parameters)
        )

    def _side_dict(self) -> dict[str, Any]:
        def number(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        out: dict[str, Any] = self.parameters.to_dict()
        out.update(
            rmse=float(self.rmse),
            stderr={k: number(self.stderr[k]) for k in PARAMETER_NAMES},
            ci95={
                k: ([float(lo), float(hi)] if np.isfinite(lo) and np.isfinite(hi) else None)
                for k, (lo, hi) in ((k, self.ci95[k]) for k in PARAMETER_NAMES)
            },
            n_points=int(self.n_points),
            speed_range=[float(self.speed_min), float(self.speed_max)],
            direction=self.direction,
            loss=self.loss,
            fixed=list(self.fixed),
            warnings=list(self.warnings),
        )
        return out

    def to_dict(self) -> dict[str, Any]:
        """``{"F_C", "F_S", "v_s", "delta", "F_v", "rmse", "stderr", "ci95", "n_points",
        "warnings", "speed_range", "direction", "loss", "fixed", "asymmetric"}``; ``stderr`` and
        ``ci95`` values are ``None`` for fixed or undetermined parameters. When asymmetric, the
        top-level keys hold the positive-velocity set and ``"negative"`` the same keys for the
        negative-velocity set (magnitudes: F_C, F_S >= 0 act against the motion)."""
        out = self._side_dict()
        out["asymmetric"] = self.asymmetric
        if self.negative is not None:
            out["negative"] = self.negative._side_dict()
        return out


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
    """Fit ``g(u)`` to ``y = sign(v) F`` (both as magnitudes) for one data set."""
    names = PARAMETER_NAMES
    free = [i for i, name in enumerate(names) if name not in fixed]
    p = len(free)
    n = speed.shape[0]
    if n < p:
        raise ValueError(
            f"{n} points ({direction} velocities) cannot determine {p} free friction parameters"
        )
    u_min, u_max = float(speed.min()), float(speed.max())
    # Upper bounds keep an ill-posed fit from wandering to absurd values: no friction component
    # is allowed to exceed ten times the largest force measured.
    force_cap = 10.0 * max(float(np.max(np.abs(y))), np.finfo(float).tiny)
    lower = np.array([0.0, 0.0, np.log(u_min * 1e-3), _DELTA_BOUNDS[0], 0.0])
    upper = np.array(
        [force_cap, force_cap, np.log(u_max * 1e2), _DELTA_BOUNDS[1], force_cap / u_max]
    )

    def full(theta_free: np.ndarray, template: np.ndarray) -> np.ndarray:
        theta = template.copy()
        theta[free] = theta_free
        return theta

    def params(theta: np.ndarray) -> StribeckParameters:
        return StribeckParameters(
            F_C=theta[0], F_S=theta[1], v_s=np.exp(theta[2]), delta=theta[3], F_v=theta[4]
        )

    def residual(theta: np.ndarray) -> np.ndarray:
        return (y - friction_magnitude(speed, params(theta))) / sigma

    def jacobian(theta: np.ndarray) -> np.ndarray:
        jac = friction_magnitude_jacobian(speed, params(theta))
        jac[:, 2] *= np.exp(theta[2])  # d/d ln v_s
        return -jac / sigma[:, None]

    starts = _starting_points(speed, y, delta_start)
    for start in starts:
        for i, name in enumerate(names):
            if name in fixed:
                start[i] = np.log(fixed[name]) if name == "v_s" else fixed[name]
    template = starts[0].copy()
    # A vanishing ridge towards the data's own reading (the first start) decides the directions
    # the data leave flat (e.g. F_C vs F_S vs F_v when all runs share one speed), so an ill-posed
    # fit stays at plain values instead of drifting to the bounds. Its weight makes a deviation of
    # a whole force level cost as much as residuals of 1e-4 of the force level: the bias on
    # identifiable parameters is of order 1e-8 relative.
    level = float(np.median(np.abs(y / sigma)))
    ridge_scale = np.array([np.max(np.abs(y)), np.max(np.abs(y)), 1.0, 1.0, np.max(np.abs(y)) / u_max])
    ridge_weight = 1e-4 * np.sqrt(n) * level / ridge_scale[free]
    prior = template[free]

    def objective(x: np.ndarray) -> np.ndarray:
        return np.concatenate((residual(full(x, template)), ridge_weight * (x - prior)))

    def objective_jac(x: np.ndarray) -> np.ndarray:
        return np.vstack((jacobian(full(x, template))[:, free], np.diag(ridge_weight)))

    def solve(x0: np.ndarray, **options: Any) -> optimize.OptimizeResult:
        x0 = np.clip(x0, lower[free], upper[free])
        x0 = np.where(x0 == lower[free], lower[free] + 1e-9 * (1.0 + np.abs(lower[free])), x0)
        x0 = np.where(x0 == upper[free], upper[free] - 1e-9 * (1.0 + np.abs(upper[free])), x0)
        return optimize.least_squares(
            objective, x0, jac=objective_jac, bounds=(lower[free], upper[free]),
            x_scale="jac", method="trf", **options,
        )

    result = None
    for start in starts:
        trial = solve(start[free])
        if result is None or trial.cost < result.cost:
            result = trial
    if loss != "linear":
        if f_scale is None:
            f_scale = max(_robust_sigma(result.fun[:n]), 1e-12 * max(1.0, level))
        result = solve(result.x, loss=loss, f_scale=f_scale)
    theta = full(result.x, template)
    fitted = params(theta)
    r = residual(theta)
    jac = jacobian(theta)[:, free]
    warnings = list(notes)

    # ---- covariance of the free parameters (theta space)
    dof = n - p
    cov_free = np.full((p, p), np.inf)
    if dof > 0:
        if loss == "linear":
            a_matrix = jac.T @ jac
            b_matrix = a_matrix * float(r @ r) / dof
        else:
            z = (r / f_scale) ** 2
            rho1, rho2 = _loss_derivatives(z, loss)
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
        keep = eigval > _RANK_TOLERANCE * max(float(eigval.max()), 0.0)
        inv = (eigvec[:, keep] / eigval[keep]) @ eigvec[:, keep].T / np.outer(scale, scale)
        cov_free = inv @ b_matrix @ inv
        # Parameters carried by the null space are not determined at all.
        loading = np.sum(eigvec[:, ~keep] ** 2, axis=1)
        for k in np.flatnonzero(loading > 1e-2):
            cov_free[k, :] = cov_free[:, k] = np.inf
            warnings.append(
                f"{names[free[k]]} is not identifiable from these points (Jacobian rank-deficient)"
            )
    else:
        warnings.append(f"{n} points for {p} free parameters: no degrees of freedom left for errors")

    cov_theta = np.full((5, 5), np.nan)
    cov_theta[np.ix_(free, free)] = cov_free
    # delta method, ln v_s -> v_s
    to_natural = np.ones(5)
    to_natural[2] = fitted.v_s
    covariance = cov_theta * np.outer(to_natural, to_natural)
    t_value = float(stats.t.ppf(0.975, dof)) if dof > 0 else np.inf
    stderr: dict[str, float] = {}
    ci95: dict[str, tuple[float, float]] = {}
    for i, name in enumerate(names):
        if name in fixed:
            stderr[name], ci95[name] = np.nan, (np.nan, np.nan)
            continue
        se_theta = float(np.sqrt(cov_theta[i, i])) if np.isfinite(cov_theta[i, i]) else np.inf
        stderr[name] = se_theta * to_natural[i]
        if not np.isfinite(se_theta):
            ci95[name] = (-np.inf, np.inf)
        elif name == "v_s":
            with np.errstate(over="ignore"):
                ci95[name] = (float(np.exp(theta[2] - t_value * se_theta)),
                              float(np.exp(theta[2] + t_value * se_theta)))
        else:
            ci95[name] = (theta[i] - t_value * se_theta, theta[i] + t_value * se_theta)

    # ---- what the velocities present can and cannot say
    rmse = float(np.sqrt(np.mean((y - friction_magnitude(speed, fitted)) ** 2)))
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
    for i in free:
        name = names[i]
        value = getattr(fitted, name)
        at_bound = any(
            np.isfinite(b) and abs(theta[i] - b) <= 1e-9 * (1.0 + abs(b)) for b in (lower[i], upper[i])
        )
        if at_bound:
            warnings.append(f"{name} = {value:.3g} sits on its bound: its standard error is not valid")
        elif np.isfinite(stderr[name]) and stderr[name] > _MAX_RELATIVE_STDERR * abs(value):
            warnings.append(
                f"{name} is not determined by the data (stderr {stderr[name]:.3g} vs value {value:.3g})"
            )
    return FrictionFit(
        parameters=fitted, stderr=stderr, ci95=ci95, rmse=rmse, n_points=n,
        speed_min=u_min, speed_max=u_max, direction=direction, loss=loss,
        f_scale=float(f_scale) if f_scale is not None else float("nan"),
        fixed=tuple(name for name in names if name in fixed), warnings=tuple(warnings),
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
        return float(np.sum(full.f_scale**2 * _loss_value((r / full.f_scale) ** 2, full.loss)))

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
    arrays = _vectors(velocity=velocity, force=force)
    v, f = arrays["velocity"], arrays["force"]
    if v.shape[0] == 0:
        raise ValueError("no friction points given")
    if loss not in _LOSSES:
        raise ValueError(f"loss must be one of {_LOSSES}, got {loss!r}")
    if f_scale is not None and not f_scale > 0.0:
        raise ValueError(f"f_scale must be > 0, got {f_scale!r}")
    fixed = dict(fixed or {})
    unknown = sorted(set(fixed) - set(PARAMETER_NAMES))
    if unknown:
        raise ValueError(f"fixed names unknown parameters {unknown}; known: {PARAMETER_NAMES}")
    if isinstance(delta, str):
        if delta != "free":
            raise ValueError(f"delta must be a number or 'free', got {delta!r}")
        if "delta" in fixed:
            raise ValueError("delta='free' contradicts fixed['delta']")
        delta_start = 2.0
    else:
        delta = float(delta)
        if not _DELTA_BOUNDS[0] <= delta <= _DELTA_BOUNDS[1]:
            raise ValueError(f"delta must lie in {_DELTA_BOUNDS} or be 'free', got {delta!r}")
        fixed.setdefault("delta", delta)
        delta_start = fixed["delta"]
    StribeckParameters(**{**dict(F_C=0.0, F_S=0.0, v_s=1.0, delta=2.0, F_v=0.0), **fixed})
    if sigma is None:
        s = np.ones_like(v)
    else:
        s = _vectors(velocity=v, sigma=sigma)["sigma"]
        if np.any(s <= 0.0):
            raise ValueError("sigma must be > 0 everywhere")

    moving = v != 0.0
    notes: list[str] = []
    if not np.all(moving):
        notes.append(f"{int(np.count_nonzero(~moving))} zero-velocity points dropped (eq. 20 needs v != 0)")
    if not np.any(moving):
        raise ValueError("all velocities are zero: friction cannot be identified")
    v, f, s = v[moving], f[moving], s[moving]
    # Sliding friction opposes the motion: with F_C, F_S, F_v >= 0, eq. 20 cannot produce a force
    # of the other sign. Such points are pre-sliding just after a reversal (or a sign error).
    aiding = v * f <= 0.0
    if np.count_nonzero(aiding) > 0.5 * v.shape[0]:
        raise ValueError(
            f"{int(np.count_nonzero(aiding))} of {v.shape[0]} points have force and velocity of "
            "opposite sign: the force channel's sign convention is probably reversed"
        )
    if np.any(aiding):
        notes.append(
            f"{int(np.count_nonzero(aiding))} points with force not of the velocity's sign dropped "
            "(pre-sliding after a reversal: outside eq. 20)"
        )
        v, f, s = v[~aiding], f[~aiding], s[~aiding]
    if not min_speed_ratio >= 1.0:
        raise ValueError(f"min_speed_ratio must be >= 1, got {min_speed_ratio!r}")
    kwargs = dict(
        fixed=fixed, delta_start=delta_start, loss=loss, f_scale=f_scale,
        min_speed_ratio=min_speed_ratio,
    )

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


@dataclass(frozen=True, eq=False)
class FrictionAxesFit:
    """Friction fits of several axes (``axes["y1"]``, ``axes["y2"]``)."""

    axes: Mapping[str, FrictionFit]

    def to_dict(self) -> dict[str, Any]:
        """``{"axes": {"y1": FrictionFit.to_dict(), "y2": ...}}``."""
        return {"axes": {name: fit.to_dict() for name, fit in self.axes.items()}}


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
        raise ValueError(f"axis channel holds codes {unknown}; expected 1.0 (y1) or 2.0 (y2)")
    by_name = {name: code for code, name in AXIS_NAMES.items()}
    masks = {}
    for name in names:
        if name not in by_name:
            raise ValueError(f"unknown axis {name!r}; known: {sorted(by_name)}")
        mask = axis == by_name[name]
        if not np.any(mask):
            raise ValueError(f"no data for axis {name!r} (axis code {by_name[name]})")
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
    arrays = _vectors(axis=axis, velocity=velocity, force=force)
    sigma = kwargs.pop("sigma", None)
    if sigma is not None:
        sigma = _vectors(axis=arrays["axis"], sigma=sigma)["sigma"]
    masks = axis_masks(arrays["axis"], axes)
    fits = {
        name: fit_friction(
            arrays["velocity"][mask], arrays["force"][mask],
            sigma=None if sigma is None else sigma[mask], **kwargs,
        )
        for name, mask in masks.items()
    }
    return FrictionAxesFit(axes=fits)
