"""Steady-state points from raw runs: velocity from position (Savitzky-Golay), constant-level
segments, and one ``(v, F)`` plateau per constant-velocity run (paper Fig. 7)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage, signal

from ...errors import InvalidInput
from .arguments import check_time, odd_window, robust_sigma, vector, vectors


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
    arrays = vectors(time=time, position=position)
    t, x = arrays["time"], arrays["position"]
    check_time(t)
    n = t.shape[0]
    window = odd_window("window", window, n)
    if not 1 <= int(polyorder) <= window - 2:
        raise InvalidInput(f"polyorder must be in [1, window - 2] = [1, {window - 2}], got {polyorder!r}")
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
    x = vector("values", values)
    n = x.shape[0]
    window = odd_window("window", window, n)
    if rel_tolerance < 0.0:
        raise InvalidInput(f"rel_tolerance must be >= 0, got {rel_tolerance!r}")
    if int(min_samples) < 1:
        raise InvalidInput(f"min_samples must be >= 1, got {min_samples!r}")
    if abs_tolerance is None:
        abs_tolerance = 3.0 * robust_sigma(np.diff(x)) / np.sqrt(2.0)
    elif abs_tolerance < 0.0:
        raise InvalidInput(f"abs_tolerance must be >= 0, got {abs_tolerance!r}")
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
    noise = 3.0 * robust_sigma(tail - ndimage.median_filter(tail, size=min(size, tail.shape[0])))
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
    arrays = vectors(time=time, velocity=velocity, force=force)
    t, v, f = arrays["time"], arrays["velocity"], arrays["force"]
    check_time(t)
    if min_speed < 0.0:
        raise InvalidInput(f"min_speed must be >= 0 m/s, got {min_speed!r}")
    if abs_tolerance is None:
        abs_tolerance = 3.0 * robust_sigma(np.diff(v)) / np.sqrt(2.0)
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
