"""Synchronous-error runs: two parallel, uncoupled P-PI servo loops driving the 5-DOF model.

The paper's controller (CCSMC, eq. 23-32) has no simulation issue yet, so these runs use the
simplest controller a DDFS is commissioned with, documented here and recorded in the dataset's
``meta.controller`` and ``truth["controller"]``: each axis i, on its own (parallel uncoupled,
same reference for both),

    v_cmd,i = v_ref + K_p (y_ref - s_i)                 (position loop on grating scale i)
    F_i     = K_v e_i + K_i integral(e_i),  e_i = v_cmd,i - v_enc,i   (velocity PI on the nut)

with s_i the grating-scale reading (stage y at screw line i, quantised to 0.1 um) and v_enc,i
the nut velocity from the encoder (backward difference). Default gains put the velocity loop
at ``velocity_bandwidth_hz`` for the axis's equivalent mass: K_v = m_i 2 pi f_v,
K_i = K_v 2 pi f_v / 4, K_p = 2 pi f_v / 8.

The plant is the full 5-DOF model with the modal damping of the rig (C = M Phi diag(c_r)
Phi^T M), discretised with a zero-order hold over the controller period (the DAC holds the
force), plus each nut's friction of eq. 20 evaluated at the start of the step. Explicit
friction needs a smooth sign: tanh(v / v_eps) with v_eps chosen so the step stays stable,
stated in the truth.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from ..dynamics import system_matrices
from ..friction_model import StribeckParameters, friction_magnitude
from ..measurement import Measurement
from ..rig import RigParameters
from .friction_runs import AXES, equivalent_masses, friction_truth
from .linear import ModalSimulator
from .record import BenchRecord
from .sensors import GRATING_RESOLUTION_M, encoder_resolution, scale_vector

__all__ = ["sync_error_run", "CONTROLLER_NAME"]

CONTROLLER_NAME = "parallel uncoupled P-PI"


def _smooth_friction(v: np.ndarray, p: StribeckParameters, v_eps: float) -> np.ndarray:
    return np.tanh(v / v_eps) * friction_magnitude(np.abs(v), p) - np.sign(v) * p.F_v * np.abs(v) + p.F_v * v


def sync_error_run(params: RigParameters, rng: np.random.Generator, *, X_g: float | None = None, Z_g: float | None = None,
                   amplitude_m: float = 0.1, peak_velocity: float = 0.1, duration_s: float | None = None,
                   sample_rate_hz: float = 5000.0, velocity_bandwidth_hz: float = 10.0, with_friction: bool = True,
                   friction=None, name: str | None = None) -> BenchRecord:
    """Closed-loop run on a sinusoidal reference (kind ``sync_error``), y2 - y1 from the grating scales.

    Parameters
    ----------
    amplitude_m, peak_velocity : float
        Reference y_ref = A (1 - cos(omega t)) with omega = peak_velocity / A (m, m/s).
    duration_s : float, optional
        Default one period 2 pi / omega.
    sample_rate_hz : float
        Controller and recording rate (Hz); the paper's scales run at 10 kHz.
    velocity_bandwidth_hz : float
        Sets the default gains (module docstring).

    Returns
    -------
    BenchRecord
        Channels ``time, y1_ref, y1, y2_ref, y2`` (m; y1/y2 are the grating scales) and
        ``force_y1``/``force_y2`` (N). ``truth`` holds the controller and its gains, the
        friction smoothing, and the RMS and peak synchronous error of the noise-free plant.
    """
    if not (amplitude_m > 0 and peak_velocity > 0 and sample_rate_hz > 0 and velocity_bandwidth_hz > 0):
        raise ValueError("amplitude_m, peak_velocity, sample_rate_hz and velocity_bandwidth_hz must be > 0")
    rig = params.with_changes(Z_g=params.Z_g if Z_g is None else Z_g, X_g=params.X_g if X_g is None else X_g)
    dt = 1.0 / sample_rate_hz
    omega = peak_velocity / amplitude_m
    duration = 2.0 * np.pi / omega if duration_s is None else float(duration_s)
    n = int(round(duration * sample_rate_hz))
    t = np.arange(n) * dt
    y_ref = amplitude_m * (1.0 - np.cos(omega * t))
    v_ref = amplitude_m * omega * np.sin(omega * t)

    M, K = system_matrices(rig)
    sim = ModalSimulator.build(rig, sample_rate_hz)
    phi = sim.shapes
    C = M @ phi @ np.diag(sim.c_r) @ phi.T @ M
    Minv = np.linalg.inv(M)
    nd = M.shape[0]
    A = np.block([[np.zeros((nd, nd)), np.eye(nd)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((nd, 2)), Minv[:, :2]])  # forces on nut 1 and nut 2 (DOFs y1, y2)
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(2 * nd), np.zeros((2 * nd, 2))), dt, method="zoh")

    masses = equivalent_masses(rig)
    w_v = 2.0 * np.pi * velocity_bandwidth_hz
    gains = {ax: {"K_p": w_v / 8.0, "K_v": masses[ax] * w_v, "K_i": masses[ax] * w_v**2 / 4.0} for ax in AXES}
    fr = friction_truth(rig, friction) if with_friction else None
    # explicit friction is stable when its smoothed slope F/v_eps keeps dt * slope / m_nut < 1
    m_nut = min(rig.m_y1 + rig.reflected_mass("y1"), rig.m_y2 + rig.reflected_mass("y2"))  # the DOF masses
    v_eps = max(5e-4, 2.0 * max(p.F_S for p in fr.values()) * dt / m_nut) if fr else None

    S = np.vstack([scale_vector(rig, "y1"), scale_vector(rig, "y2")])
    enc_step = encoder_resolution(rig)
    x = np.zeros(2 * nd)
    integ = np.zeros(2)
    enc_prev = np.zeros(2)
    scales = np.zeros((2, n))
    clean = np.zeros((2, n))
    forces = np.zeros((2, n))
    Kp = np.array([gains[a]["K_p"] for a in AXES])
    Kv = np.array([gains[a]["K_v"] for a in AXES])
    Ki = np.array([gains[a]["K_i"] for a in AXES])
    for k in range(n):
        s_true = S @ x[:nd]
        clean[:, k] = s_true
        s_meas = np.round(s_true / GRATING_RESOLUTION_M) * GRATING_RESOLUTION_M
        scales[:, k] = s_meas
        enc = np.round(x[:2] / enc_step) * enc_step
        v_enc = (enc - enc_prev) / dt
        enc_prev = enc
        v_cmd = v_ref[k] + Kp * (y_ref[k] - s_meas)
        err = v_cmd - v_enc
        integ += err * dt
        u = Kv * err + Ki * integ
        forces[:, k] = u
        if fr is not None:
            u = u - np.array([_smooth_friction(np.array(x[nd + i]), fr[a], v_eps) for i, a in enumerate(AXES)])
        x = Ad @ x + Bd @ u
    sync_clean = clean[1] - clean[0]
    m = Measurement.from_arrays(
        {"time": t, "y1_ref": y_ref, "y1": scales[0], "y2_ref": y_ref, "y2": scales[1],
         "force_y1": forces[0], "force_y2": forces[1]},
        units={"time": "s", "y1_ref": "m", "y1": "m", "y2_ref": "m", "y2": "m", "force_y1": "N", "force_y2": "N"},
        sample_rate=sample_rate_hz, meta={"synthetic": True})
    meta = {"X_g": rig.X_g, "Z_g": rig.Z_g, "controller": CONTROLLER_NAME, "amplitude_m": amplitude_m,
            "peak_velocity": peak_velocity, "sensors": {"grating_resolution_m": GRATING_RESOLUTION_M}}
    truth = {"controller": {"name": CONTROLLER_NAME, "gains": gains, "velocity_bandwidth_hz": velocity_bandwidth_hz,
                            "position_feedback": "grating scales", "velocity_feedback": "motor encoders (backward difference)",
                            "note": "stand-in for CCSMC/NCCSMC until the simulation issue lands"},
             "friction": None if fr is None else {a: p.to_dict() for a, p in fr.items()},
             "friction_smoothing_v_eps": v_eps,
             "sync_error_rms": float(np.sqrt(np.mean(sync_clean**2))), "sync_error_peak": float(np.max(np.abs(sync_clean))),
             "rig": rig.to_dict()}
    stem = name or f"sync_xg{rig.X_g * 1e3:.0f}_zg{rig.Z_g * 1e3:.0f}"
    return BenchRecord(name=stem, kind="sync_error", measurement=m, meta=meta, truth=truth)
