"""Moves with acceleration: constant-acceleration runs (eq. 21) and closed-loop pitch-error runs (eq. 3, 16)."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .. import control
from ..errors import InvalidInput
from ..friction_model import friction_force
from ..measurement import Measurement
from ..rig import RigParameters
from .friction_runs import AXES, equivalent_masses, friction_truth
from .linear import ModalSimulator
from .record import BenchRecord, quantise
from .servo import record_every

__all__ = ["trapezoid_profile", "accel_run", "pitch_error_run", "quasi_static_pitch_per_acceleration"]


def trapezoid_profile(distance_m: float, v_max: float, acceleration: float, sample_rate_hz: float,
                      *, dwell_s: float = 0.1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Acceleration, velocity and position of a point-to-point move, sampled from rest.

    The acceleration is piecewise constant over whole samples (+a, 0, -a, then ``dwell_s`` at
    rest); velocity and position are its exact integrals at the sample instants.

    Returns
    -------
    a, v, x : numpy.ndarray
        m/s^2, m/s, m; shape (n,).
    """
    if not (distance_m > 0 and v_max > 0 and acceleration > 0 and sample_rate_hz > 0):
        raise InvalidInput(f"distance_m, v_max, acceleration and sample_rate_hz must be > 0, got "
                         f"{distance_m!r}, {v_max!r}, {acceleration!r}, {sample_rate_hz!r}")
    dt = 1.0 / sample_rate_hz
    v_peak = min(v_max, np.sqrt(distance_m * acceleration))
    n_acc = max(int(round(v_peak / acceleration / dt)), 1)
    a_eff = v_peak / (n_acc * dt)
    cruise_s = max(distance_m - v_peak**2 / a_eff, 0.0) / v_peak
    n_cruise = int(round(cruise_s / dt))
    n_dwell = int(round(dwell_s / dt))
    a = np.concatenate([np.zeros(n_dwell), np.full(n_acc, a_eff), np.zeros(n_cruise), np.full(n_acc, -a_eff), np.zeros(n_dwell)])
    # exact integrals of a held over each sample interval
    v = np.concatenate([[0.0], np.cumsum(a[:-1]) * dt])
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * dt + 0.5 * a[:-1] * dt**2)])
    return a, v, x


def accel_run(params: RigParameters, rng: np.random.Generator, *, friction=None,
              accelerations: Sequence[float] = (0.5, 1.0, 2.0), v_max: float = 0.2, distance_m: float = 0.3,
              sample_rate_hz: float = 1000.0, force_noise_percent: float = 1.0,
              acceleration_noise: float = 0.01, velocity_noise: float = 1e-4, name: str = "accel_run") -> BenchRecord:
    """Constant-acceleration cycles for mass identification (kind ``accel_run``, eq. 21).

    Each axis makes, for each acceleration level, a forward and a backward trapezoidal move;
    its measured drive force (at the motor, 2 pi T_M / lead) is ``m a + F_f(v)`` with the equivalent mass of
    :func:`~.friction_runs.equivalent_masses` (both drives move together, the stage is rigid at
    these low frequencies) and the Stribeck friction of eq. 20, plus noise of
    ``force_noise_percent`` % of the peak inertial force. Acceleration and velocity carry white
    noise (m/s^2, m/s). Axis y2 runs after y1 on one time axis.

    Returns
    -------
    BenchRecord
        Channels ``time, axis, acceleration, velocity, force``; ``truth["masses"]`` holds
        ``m_y1``/``m_y2`` (kg), the values eq. 21 should return.
    """
    truth_f = friction_truth(params, friction)
    masses = equivalent_masses(params)
    if not accelerations or any(a <= 0 for a in accelerations):
        raise InvalidInput(f"accelerations must be positive m/s^2 values, got {accelerations!r}")
    pieces = {k: [] for k in ("axis", "a", "v")}
    for k, ax in enumerate(AXES):
        for level in accelerations:
            a, v, _ = trapezoid_profile(distance_m, v_max, level, sample_rate_hz)
            for sign in (1.0, -1.0):
                pieces["axis"].append(np.full(a.size, k + 1.0))
                pieces["a"].append(sign * a)
                pieces["v"].append(sign * v)
    axis = np.concatenate(pieces["axis"])
    a = np.concatenate(pieces["a"])
    v = np.concatenate(pieces["v"])
    force = np.zeros_like(a)
    for k, ax in enumerate(AXES):
        sel = axis == k + 1.0
        force[sel] = masses[ax] * a[sel] + friction_force(v[sel], truth_f[ax])
        sigma = masses[ax] * max(accelerations) * force_noise_percent / 100.0
        force[sel] += rng.standard_normal(int(sel.sum())) * sigma
    t = np.arange(a.size) / sample_rate_hz
    m = Measurement.from_arrays(
        {"time": t, "axis": axis, "acceleration": a + rng.standard_normal(a.size) * acceleration_noise,
         "velocity": v + rng.standard_normal(v.size) * velocity_noise, "force": force},
        units={"time": "s", "axis": "", "acceleration": "m/s^2", "velocity": "m/s", "force": "N"},
        sample_rate=sample_rate_hz, meta={"synthetic": True})
    # the X_g of the test travels with the record: eq. 21's stage share depends on it
    meta = {"accelerations": list(accelerations), "v_max": v_max, "distance_m": distance_m,
            "force_noise_percent": force_noise_percent, "X_g": params.X_g}
    truth = {"masses": {"m_y1": masses["y1"], "m_y2": masses["y2"]},
             "mass_model": "m_ri + m_yi + m_s l_j / L: reflected drive mass, nut-side mass and the share of the stage each drive accelerates without yaw",
             "reflected_drive_mass": {"m_y1": params.reflected_mass("y1"), "m_y2": params.reflected_mass("y2")},
             "friction": {ax: p.to_dict() for ax, p in truth_f.items()}, "rig": params.to_dict()}
    return BenchRecord(name=name, kind="accel_run", measurement=m, meta=meta, truth=truth)


def quasi_static_pitch_per_acceleration(params: RigParameters) -> float:
    """Pitch theta_gx (rad) per m/s^2 of a steady acceleration driven by both screws (eq. 16).

    In the accelerating frame the elastic deflection is q_e = sum_{r elastic} phi_r phi_r^T f /
    omega_r^2 with f the drive forces per unit acceleration (:func:`equivalent_masses` on the
    nuts); the rigid-body mode carries the acceleration itself.
    """
    sim = ModalSimulator.build(params, 1.0e4)
    masses = equivalent_masses(params)
    f = np.array([masses["y1"], masses["y2"], 0.0, 0.0, 0.0])
    el = sim.omega_r > 0
    phi = sim.shapes[:, el]
    q = phi @ ((phi.T @ f) / sim.omega_r[el] ** 2)
    return float(q[4])


def pitch_error_run(params: RigParameters, rng: np.random.Generator, *, Z_g: float | None = None,
                    X_g: float | None = None, distance_m: float = 0.2, v_max: float = 0.1, acceleration: float = 1.0,
                    sample_rate_hz: float = 2000.0, angle_noise_rad: float = 5e-8, position_resolution_m: float = 1e-9,
                    controller: str = "pid", name: str | None = None) -> BenchRecord:
    """A laser-interferometer pitch run (kind ``pitch_error``): theta_gx during a closed-loop move.

    The truth rig is the plant of :mod:`ddfs.science.control` (friction, drives) under
    ``controller`` (designed on it) along a trapezoidal move at Table 5's 100 mm/s and 1 m/s^2.
    The drive forces act in the plane of the screw axes, Z_g below the centre of gravity, so the
    stage pitches (eq. 3, 16). The interferometer's noise (rad) and position resolution (m) are
    applied to the recorded theta_gx and stage y; the recording rate divides the 10 kHz loop.

    Returns
    -------
    BenchRecord
        Channels ``time, position, theta_gx``; ``truth`` holds the quasi-static pitch per unit
        acceleration and the peak |theta_gx| of the noise-free run.
    """
    rig = params.with_changes(Z_g=params.Z_g if Z_g is None else Z_g, X_g=params.X_g if X_g is None else X_g)
    step = record_every(sample_rate_hz)
    traj = control.point_to_point(distance_m=distance_m, v_max=v_max, a_max=acceleration, dwell_s=0.2)
    res = control.run(rig, controller=controller, trajectory=traj)
    keep = slice(None, None, step)
    theta = res.theta_gx[keep]
    m = Measurement.from_arrays(
        {"time": res.time[keep], "position": quantise(res.stage_y[keep], position_resolution_m),
         "theta_gx": theta + rng.standard_normal(theta.size) * angle_noise_rad},
        units={"time": "s", "position": "m", "theta_gx": "rad"}, sample_rate=sample_rate_hz, meta={"synthetic": True})
    meta = {"Z_g": rig.Z_g, "X_g": rig.X_g, "acceleration": acceleration, "v_max": v_max, "distance_m": distance_m,
            "controller": controller, "instrument": "laser interferometer (virtual)", "angle_noise_rad": angle_noise_rad}
    truth = {"theta_gx_per_acceleration": quasi_static_pitch_per_acceleration(rig),
             "theta_gx_peak": float(np.max(np.abs(res.theta_gx))), "acceleration": acceleration,
             "controller": {"name": controller, "gains": res.law.gains}, "rig": rig.to_dict()}
    stem = name or f"pitch_zg{rig.Z_g * 1e3:.0f}_xg{rig.X_g * 1e3:.0f}"
    return BenchRecord(name=stem, kind="pitch_error", measurement=m, meta=meta, truth=truth)
