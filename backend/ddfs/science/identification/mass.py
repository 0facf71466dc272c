"""Equivalent mass of each feed axis from constant-acceleration cycles (paper eq. 21).

Eq. 21 reads ``m_yi = (k_e (y_i - y_si) - c_yi sign(ydot_i)) / yddot_i``: the drive force (there the
screw spring force ``k_e (y_i - y_si)``) minus the friction, divided by the acceleration. The
``accel_run`` datasets carry the measured drive force directly, so per axis

    F_i - F_fric(v_i) = m_i a_i,

with ``F_fric`` the signed friction of eq. 20 (:mod:`ddfs.science.friction_model`). This departs from
eq. 21 as printed: the screw spring's force accelerates the stage's share only (about 255 kg per axis
on the paper rig, reflected reading), the force at the motor (from its current) also the rotor and the
nut (about 526 kg); the datasets carry the latter (docs/paper-notes.md, "Equivalent masses"). Dividing single
samples, as eq. 21 is written, amplifies noise wherever ``a`` is small; here ``m`` is the least-squares
solution over all samples of the constant-acceleration phases, ``m = sum(a (F - F_fric)) / sum(a^2)``.
Samples near a velocity reversal are excluded: friction jumps there and eq. 20 is undefined at
``v = 0``.

Uncertainty. ``stderr`` is the least-squares standard error assuming independent residuals. Residuals
of one phase are correlated in time (a friction-model error is a bias that lasts the whole phase),
so the spread of the per-phase estimates, ``stderr_between_phases``, is also given; trust the larger.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from scipy import stats

from ddfs.science.errors import InvalidInput
from ddfs.science.friction_model import StribeckParameters, friction_force
from ddfs.science.identification.friction import FrictionAxesFit, FrictionFit, axis_masks, find_constant_segments
from ddfs.science.identification.friction.arguments import check_time, vectors

__all__ = ["AxisMass", "MassFit", "identify_mass", "implied_nut_masses"]

FrictionSource = FrictionAxesFit | Mapping[str, Any]


@dataclass(frozen=True, eq=False)
class AxisMass:
    """Mass identified on one axis.

    Attributes
    ----------
    mass : float, kg
    stderr : float, kg
        Least-squares standard error (independent residuals assumed).
    stderr_between_phases : float, kg
        Standard deviation of the per-phase masses / sqrt(number of phases); ``nan`` with one phase.
    ci95 : (float, float), kg
        ``mass -/+ t * max(stderr, stderr_between_phases)``.
    offset : float, N
        Fitted constant force (``fit_offset=True``), else 0.
    rmse : float, N
        RMS of ``F - F_fric - m a - offset`` over the samples used.
    n_samples, n_phases : int
    phase_masses : tuple of float, kg
        Mass from each phase alone.
    acceleration : numpy.ndarray, m/s^2, shape (n_samples,)
        The samples the fit used, in time order.
    net_force : numpy.ndarray, N, shape (n_samples,)
        Their drive force minus friction, ``F - F_fric(v)``: the left side of ``F - F_fric = m a
        (+ offset)``, what a plot of the fit draws against ``acceleration``.
    """

    mass: float
    stderr: float
    stderr_between_phases: float
    ci95: tuple[float, float]
    offset: float
    rmse: float
    n_samples: int
    n_phases: int
    phase_masses: tuple[float, ...]
    acceleration: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)
    net_force: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)

    def to_dict(self) -> dict[str, Any]:
        def number(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        return {
            "mass": float(self.mass),
            "stderr": number(self.stderr),
            "stderr_between_phases": number(self.stderr_between_phases),
            "ci95": [number(self.ci95[0]), number(self.ci95[1])],
            "offset": float(self.offset),
            "rmse": float(self.rmse),
            "n_samples": int(self.n_samples),
            "n_phases": int(self.n_phases),
            "phase_masses": [float(m) for m in self.phase_masses],
        }


@dataclass(frozen=True, eq=False)
class MassFit:
    """Equivalent masses of the axes (eq. 21); ``axes["y1"]``, ``axes["y2"]``."""

    axes: Mapping[str, AxisMass]
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """``{"m_y1", "m_y2", "stderr": {"m_y1", "m_y2"}, "ci95", "n_samples", "rmse", "axes",
        "warnings"}``; ``m_<axis>`` is ``None`` for an axis not identified."""
        out: dict[str, Any] = {}
        for name in ("y1", "y2"):
            out[f"m_{name}"] = float(self.axes[name].mass) if name in self.axes else None
        details = {name: fit.to_dict() for name, fit in self.axes.items()}
        out["stderr"] = {f"m_{name}": d["stderr"] for name, d in details.items()}
        out["ci95"] = {f"m_{name}": d["ci95"] for name, d in details.items()}
        out["n_samples"] = {name: d["n_samples"] for name, d in details.items()}
        out["rmse"] = {name: d["rmse"] for name, d in details.items()}
        out["axes"] = details
        out["warnings"] = list(self.warnings)
        return out


def implied_nut_masses(equivalent: Mapping[str, float | None], *, stage_share: Mapping[str, float],
                       reflected: Mapping[str, float]) -> dict[str, float | None]:
    """Nut-side masses m_yi (eq. 14) implied by eq. 21's equivalent masses, kg.

    Eq. 21 measures m_eqi = m_ri + m_yi + stage share (:meth:`RigParameters.drive_masses`), so
    m_yi = m_eqi - m_ri - share_i.

    Parameters
    ----------
    equivalent : mapping
        ``{"m_y1": kg or None, "m_y2": ...}`` as :meth:`MassFit.to_dict` gives them.
    stage_share : mapping
        ``{"y1": kg, "y2": kg}`` at the X_g of the test (:meth:`RigParameters.stage_shares`).
    reflected : mapping
        ``{"y1": kg, "y2": kg}``: the reflected drive mass of each axis (0 in the nut-only reading).

    Returns
    -------
    dict
        ``{"m_y1": kg or None, "m_y2": kg or None}``.
    """
    out: dict[str, float | None] = {}
    for axis in ("y1", "y2"):
        m = equivalent.get(f"m_{axis}")
        out[f"m_{axis}"] = None if m is None else float(m) - float(reflected[axis]) - float(stage_share[axis])
    return out


def _friction_of_axis(friction: FrictionSource, name: str) -> Callable[[np.ndarray], np.ndarray]:
    """Signed friction force ``v -> F`` for one axis from a fit or rig parameters."""
    if isinstance(friction, FrictionAxesFit):
        friction = friction.axes
    if not isinstance(friction, Mapping):
        raise InvalidInput(
            f"friction must be a FrictionAxesFit or a mapping axis -> parameters, got {type(friction).__name__}"
        )
    if name not in friction:
        raise InvalidInput(f"friction parameters lack axis {name!r}; got {sorted(friction)}")
    entry = friction[name]
    if isinstance(entry, FrictionFit):
        return entry.force
    if isinstance(entry, StribeckParameters):
        return lambda v: friction_force(v, entry)
    if isinstance(entry, Mapping):
        positive = StribeckParameters.from_dict(entry)
        if isinstance(entry.get("negative"), Mapping):  # asymmetric layout of FrictionFit.to_dict
            negative = StribeckParameters.from_dict(entry["negative"])
            return lambda v: np.where(v < 0.0, friction_force(v, negative), friction_force(v, positive))
        return lambda v: friction_force(v, positive)
    raise InvalidInput(f"friction[{name!r}] has unsupported type {type(entry).__name__}")


def _phases(
    a: np.ndarray, v: np.ndarray, *, window: int, rel_tolerance: float, min_samples: int,
    min_acceleration: float, min_speed: float,
) -> list[np.ndarray]:
    """Index arrays of the usable samples of each constant-acceleration phase."""
    phases = []
    for start, stop in find_constant_segments(
        a, window=window, rel_tolerance=rel_tolerance, min_samples=min_samples
    ):
        level = float(np.median(a[start:stop]))
        if abs(level) < min_acceleration:
            continue
        index = np.arange(start, stop)
        # Drop reversal samples: eq. 20 jumps at v = 0 and the Stribeck region is least certain.
        index = index[np.abs(v[index]) >= min_speed]
        if index.size >= min_samples:
            phases.append(index)
    return phases


def identify_mass(
    time: Any,
    axis: Any,
    acceleration: Any,
    velocity: Any,
    force: Any,
    *,
    friction: FrictionSource,
    axes: Sequence[str] = ("y1", "y2"),
    fit_offset: bool = False,
    window: int = 11,
    rel_tolerance: float = 0.1,
    min_samples: int = 20,
    min_acceleration_fraction: float = 0.2,
    min_speed_fraction: float = 0.05,
) -> MassFit:
    """Least-squares equivalent mass per axis from constant-acceleration cycles (eq. 21).

    Parameters
    ----------
    time : array_like, s, shape (n,)
        Strictly increasing within each axis.
    axis : array_like, shape (n,)
        1.0 for y1, 2.0 for y2 (the ``accel_run`` layout).
    acceleration : array_like, m/s^2, shape (n,)
    velocity : array_like, m/s, shape (n,)
    force : array_like, N, shape (n,)
        Measured drive force of the axis.
    friction : FrictionAxesFit or mapping
        Per-axis friction: a :class:`FrictionAxesFit`, or ``{"y1": p, "y2": p}`` with ``p`` a
        :class:`FrictionFit`, :class:`StribeckParameters` or a dict like the rig's friction field
        ``{"F_C", "F_S", "v_s", "delta", "F_v"}`` (SI; ``delta`` defaults to 2; an asymmetric
        ``"negative"`` sub-dict is honoured).
    axes : sequence of str
        Axes to identify; each must have data.
    fit_offset : bool
        Also fit a constant force (sensor bias, gravity on an inclined axis); eq. 21 has none.
    window, rel_tolerance, min_samples
        Phase detection on the acceleration (see :func:`find_constant_segments`).
    min_acceleration_fraction : float
        Phases with ``|a|`` below this fraction of the axis's largest phase level are dropped
        (cruise and standstill carry no mass information).
    min_speed_fraction : float
        Samples with ``|v|`` below this fraction of the axis's largest ``|v|`` are dropped.

    Returns
    -------
    MassFit
    """
    arrays = vectors(time=time, axis=axis, acceleration=acceleration, velocity=velocity, force=force)
    for name, value in (("min_acceleration_fraction", min_acceleration_fraction),
                        ("min_speed_fraction", min_speed_fraction)):
        if not 0.0 <= value < 1.0:
            raise InvalidInput(f"{name} must lie in [0, 1), got {value!r}")
    masks = axis_masks(arrays["axis"], axes)
    results: dict[str, AxisMass] = {}
    warnings: list[str] = []
    for name, mask in masks.items():
        t, a, v, f = (arrays[k][mask] for k in ("time", "acceleration", "velocity", "force"))
        check_time(t)
        friction_of = _friction_of_axis(friction, name)
        phases = _axis_phases(a, v, window=window, rel_tolerance=rel_tolerance, min_samples=min_samples,
                              min_acceleration_fraction=min_acceleration_fraction, min_speed_fraction=min_speed_fraction)
        if not phases:
            raise InvalidInput(f"no constant-acceleration phase found for axis {name!r}")
        results[name] = _axis_mass(name, a, v, f, phases, friction_of=friction_of, fit_offset=fit_offset, warnings=warnings)
    return MassFit(axes=results, warnings=tuple(warnings))


def _axis_phases(a: np.ndarray, v: np.ndarray, *, window: int, rel_tolerance: float, min_samples: int,
                 min_acceleration_fraction: float, min_speed_fraction: float) -> list[np.ndarray]:
    """The sample indices of one axis's constant-acceleration phases (:func:`_phases`), the
    thresholds scaled by the axis's largest phase level and its largest speed."""
    peak = float(np.max(np.abs(np.asarray(
        [np.median(a[s:e]) for s, e in find_constant_segments(
            a, window=window, rel_tolerance=rel_tolerance, min_samples=min_samples)] or [0.0]
    ))))
    return _phases(
        a, v, window=window, rel_tolerance=rel_tolerance, min_samples=min_samples,
        min_acceleration=max(min_acceleration_fraction * peak, np.finfo(float).tiny),
        min_speed=min_speed_fraction * float(np.max(np.abs(v))),
    )


def _axis_mass(name: str, a: np.ndarray, v: np.ndarray, f: np.ndarray, phases: list[np.ndarray], *,
               friction_of: Callable[[np.ndarray], np.ndarray], fit_offset: bool, warnings: list[str]) -> AxisMass:
    """Eq. 21 on one axis: ``m a (+ offset) = F - F_f(v)`` by least squares over the phases'
    samples, its standard error, each phase's own mass and the spread between them."""
    index = np.concatenate(phases)
    net = f[index] - friction_of(v[index])
    design = a[index, None] if not fit_offset else np.column_stack((a[index], np.ones(index.size)))
    coef, *_ = np.linalg.lstsq(design, net, rcond=None)
    residual = net - design @ coef
    dof = index.size - design.shape[1]
    if dof <= 0:
        raise InvalidInput(f"axis {name!r}: {index.size} samples cannot fit {design.shape[1]} unknowns")
    cov = np.linalg.inv(design.T @ design) * float(residual @ residual) / dof
    stderr = float(np.sqrt(cov[0, 0]))
    phase_masses = []
    for phase in phases:
        phase_net = f[phase] - friction_of(v[phase]) - (coef[1] if fit_offset else 0.0)
        phase_masses.append(float(np.dot(a[phase], phase_net) / np.dot(a[phase], a[phase])))
    between = (
        float(np.std(phase_masses, ddof=1) / np.sqrt(len(phase_masses)))
        if len(phase_masses) > 1 else float("nan")
    )
    spread = max(stderr, between) if np.isfinite(between) else stderr
    t_value = float(stats.t.ppf(0.975, max(len(phases) - 1, 1) if np.isfinite(between) and between > stderr else dof))
    mass = float(coef[0])
    if mass <= 0.0:
        warnings.append(f"axis {name}: identified mass {mass:.3g} kg is not positive; check force sign and friction")
    if len(phases) < 2:
        warnings.append(f"axis {name}: a single constant-acceleration phase; no between-phase check")
    return AxisMass(
        mass=mass, stderr=stderr, stderr_between_phases=between,
        ci95=(mass - t_value * spread, mass + t_value * spread),
        offset=float(coef[1]) if fit_offset else 0.0,
        rmse=float(np.sqrt(np.mean(residual**2))), n_samples=int(index.size),
        n_phases=len(phases), phase_masses=tuple(phase_masses), acceleration=a[index], net_force=net,
    )
