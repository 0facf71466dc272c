"""Synchronous-error runs: the closed-loop simulation of :mod:`ddfs.science.control` on the truth rig.

The hidden truth rig is the plant (5-DOF model, its damping, the Stribeck friction of eq. 20,
the servo drives of Table 2) and the controller is designed on it (the lab commissioned its
controller on its own machine); the controller's name is in ``meta.controller`` and its gains
in ``truth["controller"]``. The loop runs at the paper's 10 kHz; the recorded channels are the
grating scales (0.1 um resolution, with the scale noise given) at ``sample_rate_hz``.
"""

from __future__ import annotations

import numpy as np

from .. import control
from ..errors import InvalidInput
from ..measurement import Measurement
from ..rig import RigParameters
from .record import BenchRecord
from .sensors import GRATING_RESOLUTION_M

__all__ = ["sync_error_run", "CONTROLLER_NAME", "record_every"]

#: The controller of the bench's runs unless another is asked for: the paper's parallel
#: uncoupled control of Table 6.
CONTROLLER_NAME = "pid"


def record_every(sample_rate_hz: float, dt: float = control.CONTROL_PERIOD_S) -> int:
    """How many control periods make one recorded sample (the recording rate divides 10 kHz)."""
    step = int(round(1.0 / (sample_rate_hz * dt)))
    if step < 1 or abs(step * sample_rate_hz * dt - 1.0) > 1e-9:
        raise InvalidInput(f"sample_rate_hz must divide the control rate {1.0 / dt:g} Hz, got {sample_rate_hz!r}")
    return step


def sync_error_run(params: RigParameters, rng: np.random.Generator, *, X_g: float | None = None, Z_g: float | None = None,
                   amplitude_m: float = 0.1, peak_velocity: float = 0.1, duration_s: float | None = None,
                   sample_rate_hz: float = 5000.0, controller: str = CONTROLLER_NAME, gains=None,
                   scale_noise_m: float = 2e-8, with_friction: bool = True, name: str | None = None) -> BenchRecord:
    """Closed-loop run on the sinusoid of Fig. 18-19 (kind ``sync_error``), y2 - y1 from the grating scales.

    Parameters
    ----------
    amplitude_m, peak_velocity : float
        Reference y_ref = A (1 - cos(omega t)) with omega = peak_velocity / A (m, m/s).
    duration_s : float, optional
        Default one period 2 pi / omega.
    sample_rate_hz : float
        Recording rate (Hz); must divide the 10 kHz control rate.
    controller, gains :
        A controller of :data:`ddfs.science.control.CONTROLLERS` and gain overrides.
    scale_noise_m : float
        White noise of each grating scale before its 0.1 um quantisation, m.

    Returns
    -------
    BenchRecord
        Channels ``time, y1_ref, y1, y2_ref, y2`` (m; y1/y2 are the grating scales),
        ``theta_gx`` (rad, the true pitch) and ``current_y1``/``current_y2`` (A). ``truth`` holds
        the controller and its gains and the synchronous error of the noise-free plant.
    """
    rig = params.with_changes(Z_g=params.Z_g if Z_g is None else Z_g, X_g=params.X_g if X_g is None else X_g)
    step = record_every(sample_rate_hz)
    traj = control.sinusoid(amplitude_m=amplitude_m, peak_velocity=peak_velocity, duration_s=duration_s)
    sensors = control.SensorModel(quantise=True, noise_std=(0.0, 0.0, scale_noise_m, scale_noise_m, 0.0))
    res = control.run(rig, controller=controller, gains=gains, trajectory=traj, rng=rng,
                      plant_options={"friction": with_friction, "sensors": sensors})
    keep = slice(None, None, step)
    scales = res.scales[:, keep]
    measured = np.round((scales + rng.standard_normal(scales.shape) * scale_noise_m) / GRATING_RESOLUTION_M) * GRATING_RESOLUTION_M
    ref = res.reference[:, keep]
    m = Measurement.from_arrays(
        {"time": res.time[keep], "y1_ref": ref[0], "y1": measured[0], "y2_ref": ref[1], "y2": measured[1],
         "theta_gx": res.theta_gx[keep], "current_y1": res.current[0, keep], "current_y2": res.current[1, keep]},
        units={"time": "s", "y1_ref": "m", "y1": "m", "y2_ref": "m", "y2": "m", "theta_gx": "rad", "current_y1": "A",
               "current_y2": "A"},
        sample_rate=sample_rate_hz, meta={"synthetic": True})
    metrics = res.metrics()
    meta = {"X_g": rig.X_g, "Z_g": rig.Z_g, "controller": controller, "amplitude_m": amplitude_m,
            "peak_velocity": peak_velocity, "sensors": {"grating_resolution_m": GRATING_RESOLUTION_M}}
    truth = {"controller": {"name": controller, "gains": res.law.gains, "control_period_s": res.plant.dt,
                            "design_rig": "the truth rig"},
             "friction": None if not with_friction else {a: p.to_dict() for a, p in rig.friction.items()},
             "friction_smoothing_v_eps": None if res.plant.friction is None else float(res.plant.friction.v_eps[0]),
             "sync_error_rms": float(np.sqrt(np.mean(res.sync_error**2))), "sync_error_peak": metrics["sync_max"],
             "metrics": metrics, "rig": rig.to_dict()}
    stem = name or f"sync_xg{rig.X_g * 1e3:.0f}_zg{rig.Z_g * 1e3:.0f}"
    return BenchRecord(name=stem, kind="sync_error", measurement=m, meta=meta, truth=truth)
