"""Friction runs (eq. 20): steady-state points and raw constant-velocity plateau runs per axis."""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ..errors import InvalidInput
from ..friction_model import StribeckParameters, friction_force
from ..measurement import Measurement
from ..rig import RigParameters
from .record import BenchRecord

__all__ = ["friction_truth", "friction_points", "friction_plateau_run", "PAPER_MIN_SPEED", "PAPER_MAX_SPEED",
           "equivalent_masses"]

PAPER_MIN_SPEED = 5e-3  # 5 mm/s, the slowest run of the paper (section 3.1)
PAPER_MAX_SPEED = 14.0 / 60.0  # 14 m/min
AXES = ("y1", "y2")


def friction_truth(params: RigParameters, friction: Mapping[str, StribeckParameters] | None = None) -> dict[str, StribeckParameters]:
    """Per-axis Stribeck parameters: ``friction`` if given, else the rig's (the paper preset: Table 1)."""
    if friction is not None:
        missing = [a for a in AXES if a not in friction]
        if missing:
            raise InvalidInput(f"friction must give both axes {list(AXES)}; missing {missing}")
        return {a: friction[a] if isinstance(friction[a], StribeckParameters) else StribeckParameters.from_dict(friction[a]) for a in AXES}
    if params.friction is None:
        raise InvalidInput("the rig has no friction parameters; pass friction={'y1': ..., 'y2': ...}")
    return {a: StribeckParameters.from_dict(params.friction[a].to_dict()) for a in AXES}


def equivalent_masses(params: RigParameters) -> dict[str, float]:
    """Mass each drive accelerates when both move together (the m of eq. 21), kg.

    :meth:`RigParameters.drive_masses` at the rig's X_g: the reflected drive mass (the rotor,
    J (2 pi / lead)^2, in the reflected readings), m_yi and the drive's share of the stage,
    m_s l2 / L for drive 1 and m_s l1 / L for drive 2.
    """
    return params.drive_masses()


def _check_speeds(v_min: float, v_max: float) -> None:
    if not 0 < v_min < v_max:
        raise InvalidInput(f"need 0 < v_min ({v_min!r}) < v_max ({v_max!r}) m/s")


def friction_points(params: RigParameters, rng: np.random.Generator, *, friction=None,
                    v_min: float = 2e-4, v_max: float = 0.25, n_per_direction: int = 20,
                    noise_percent: float = 1.0, both_directions: bool = True, name: str = "friction_points") -> BenchRecord:
    """Steady-state friction points (kind ``friction``, layout ``axis, velocity, force``).

    Velocities are log-spaced over [v_min, v_max] m/s (default 0.2 mm/s to 0.25 m/s, the
    range the friction fit's accuracy goals are stated on: slower than the paper's 5 mm/s, so that
    the Stribeck dip is seen), in both directions.
    Each force is eq. 20 plus Gaussian noise of ``noise_percent`` % of that point's force.
    """
    _check_speeds(v_min, v_max)
    if n_per_direction < 2:
        raise InvalidInput(f"n_per_direction must be >= 2, got {n_per_direction!r}")
    truth = friction_truth(params, friction)
    speeds = np.geomspace(v_min, v_max, n_per_direction)
    v = np.concatenate([speeds, -speeds]) if both_directions else speeds
    axis, vel, force = [], [], []
    for k, ax in enumerate(AXES):
        f = friction_force(v, truth[ax])
        axis.append(np.full(v.size, k + 1.0))
        vel.append(v)
        force.append(f + rng.standard_normal(v.size) * np.abs(f) * noise_percent / 100.0)
    m = Measurement.from_arrays({"axis": np.concatenate(axis), "velocity": np.concatenate(vel), "force": np.concatenate(force)},
                                units={"axis": "", "velocity": "m/s", "force": "N"}, meta={"synthetic": True})
    meta = {"layout": "steady-state points", "v_min": v_min, "v_max": v_max, "noise_percent": noise_percent}
    return BenchRecord(name=name, kind="friction", measurement=m, meta=meta,
                       truth={"friction": {a: p.to_dict() for a, p in truth.items()}, "rig": params.to_dict()})


def friction_plateau_run(params: RigParameters, rng: np.random.Generator, *, friction=None,
                         speeds=None, sample_rate_hz: float = 1000.0, hold_s: float = 0.6, travel_m: float = 0.5,
                         acceleration: float = 2.0, force_noise_percent: float = 1.0, velocity_noise: float = 2e-5,
                         name: str = "friction_run") -> BenchRecord:
    """Raw constant-velocity runs (kind ``friction``, layout ``time, axis, velocity, force``).

    For each axis, each speed (default: the paper's 5 mm/s to 14 m/min, log-spaced, with
    three slower ones down to 0.5 mm/s) is driven back and forth: a ramp at ``acceleration``
    m/s^2, a plateau of ``hold_s`` s (shortened so it fits ``travel_m``), a ramp down, with the
    direction alternating. The measured force is eq. 20 at the actual velocity plus the
    inertia m a of eq. 21 (:func:`equivalent_masses`) during the ramps, with noise of
    ``force_noise_percent`` % of the axis's Coulomb level; the velocity gets white noise of
    ``velocity_noise`` m/s. Axis y2 follows y1 in time (one strictly increasing time axis).
    """
    truth = friction_truth(params, friction)
    if speeds is None:
        speeds = np.concatenate([[5e-4, 1e-3, 2e-3], np.geomspace(PAPER_MIN_SPEED, PAPER_MAX_SPEED, 9)])
    speeds = np.asarray(speeds, dtype=float)
    if speeds.ndim != 1 or speeds.size < 1 or np.any(speeds <= 0):
        raise InvalidInput(f"speeds must be positive m/s values, got {speeds!r}")
    if sample_rate_hz <= 0 or hold_s <= 0 or travel_m <= 0 or acceleration <= 0:
        raise InvalidInput("sample_rate_hz, hold_s, travel_m and acceleration must be > 0")
    dt = 1.0 / sample_rate_hz
    masses = equivalent_masses(params)
    pieces_v, pieces_a, pieces_axis = [], [], []
    plateaus = []
    t_cursor = 0.0
    for k, ax in enumerate(AXES):
        for j, speed in enumerate(speeds):
            sign = 1.0 if j % 2 == 0 else -1.0
            ramp_s = speed / acceleration
            hold = min(hold_s, max(travel_m / speed - ramp_s, 0.05))
            n_ramp = max(int(np.ceil(ramp_s / dt)), 1)
            n_hold = int(round(hold / dt))
            a_ramp = speed / (n_ramp * dt)
            up = np.arange(1, n_ramp + 1) * dt * a_ramp
            v = sign * np.concatenate([up, np.full(n_hold, speed), up[::-1] - a_ramp * dt, np.zeros(20)])
            a = sign * np.concatenate([np.full(n_ramp, a_ramp), np.zeros(n_hold), np.full(n_ramp, -a_ramp), np.zeros(20)])
            plateaus.append({"axis": ax, "velocity": sign * speed, "t_start": t_cursor + n_ramp * dt,
                             "t_end": t_cursor + (n_ramp + n_hold) * dt})
            t_cursor += v.size * dt
            pieces_v.append(v)
            pieces_a.append(a)
            pieces_axis.append(np.full(v.size, k + 1.0))
    v = np.concatenate(pieces_v)
    a = np.concatenate(pieces_a)
    axis = np.concatenate(pieces_axis)
    force = np.empty_like(v)
    for k, ax in enumerate(AXES):
        sel = axis == k + 1.0
        force[sel] = friction_force(v[sel], truth[ax]) + masses[ax] * a[sel]
        force[sel] += rng.standard_normal(int(sel.sum())) * truth[ax].F_C * force_noise_percent / 100.0
    v_meas = v + rng.standard_normal(v.size) * velocity_noise
    t = np.arange(v.size) * dt
    m = Measurement.from_arrays({"time": t, "axis": axis, "velocity": v_meas, "force": force},
                                units={"time": "s", "axis": "", "velocity": "m/s", "force": "N"},
                                sample_rate=sample_rate_hz, meta={"synthetic": True})
    meta = {"layout": "raw constant-velocity runs", "speeds": speeds.tolist(), "acceleration": acceleration,
            "force_noise_percent": force_noise_percent, "velocity_noise": velocity_noise}
    truth_d = {"friction": {a_: p.to_dict() for a_, p in truth.items()}, "equivalent_masses": masses,
               "plateaus": plateaus, "rig": params.to_dict()}
    return BenchRecord(name=name, kind="friction", measurement=m, meta=meta, truth=truth_d)
