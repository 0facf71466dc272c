"""Plain-NumPy per-step twin of the compiled loop (ddfs.science.control.kernel): the test oracle.

Written from the kernel's documented step, with numpy matrix products per step instead of
scalar loops, so that it shares no code with the compiled loop.
"""

from __future__ import annotations

import numpy as np

from ddfs.science.control.law import SWITCHING
from ddfs.science.control.simulation import _initial_state, _limits


def _friction(v: np.ndarray, t) -> np.ndarray:
    """Eq. 20 with tanh(v / v_eps) for sign(v), per axis, from a plant.FrictionTable's fields."""
    return np.tanh(v / t.v_eps) * (t.F_C + (t.F_S - t.F_C) * np.exp(-np.abs(v / t.v_s) ** t.delta)) + t.F_v * v


def _with_error_sources(plant, z: np.ndarray) -> np.ndarray:
    """The sensors as the bench's error sources make them (control.error_sources, written again
    from its definitions): each encoder reads its nut less the screw's travel deviation there,
    e(p) = c p + A sin(2 pi p / lambda + phase); the interferometer adds the rails' pitch at the
    stage, theta_gx^0(y) = a + c y + A sin(2 pi y / lambda + phase)."""
    z = z.copy()
    for i, e in enumerate(plant.errors.lead):
        wavelength = plant.rig.lead if e.wavelength_m is None else e.wavelength_m
        p = z[i]
        z[i] -= 1e-6 * (e.cumulative_um_per_m * p + e.periodic_um * np.sin(2 * np.pi * p / wavelength + e.phase_rad))
    g = plant.errors.guideway_pitch
    y = 0.5 * (z[2] + z[3])
    z[4] += 1e-6 * (g.offset_urad + g.slope_urad_per_m * y + g.periodic_urad * np.sin(2 * np.pi * y / g.wavelength_m + g.phase_rad))
    return z


def _used(plant, z: np.ndarray) -> np.ndarray:
    """The readings the controller uses: with the position loop on the encoders, the scale channels carry them."""
    if plant.errors.feedback == "encoders":
        z = z.copy()
        z[2:4] = z[0:2]
    return z


def reference_run(plant, law, trajectory, rng=None, initial_state=None):
    """The same run as ``simulate``: returns (X, F, I, S, steps completed)."""
    R = trajectory.stacked()
    n = trajectory.n_steps
    Cz = plant.state_sensor_matrix
    Cv = plant.axis_velocity_matrix
    steps = plant.sensors.steps(plant.rig)
    noise = plant.sensors.noise(n, rng)
    limit = _limits(plant)
    x = _initial_state(plant, R[:, 0]) if initial_state is None else np.array(initial_state, dtype=float)
    xi = law.initial_state(_used(plant, _with_error_sources(plant, Cz @ x)), R[:, 0])
    X, F, I = np.zeros((plant.n_state, n)), np.zeros((2, n)), np.zeros((2, n))
    S = np.zeros((law.n_sliding, n))
    i_lim = np.inf if plant.current_limit_a is None else plant.current_limit_a
    mode = SWITCHING[law.switching]
    for k in range(n):
        X[:, k] = x
        if not np.all(np.abs(x) <= limit):
            return X, F, I, S, k
        r = R[:, k]
        z = _with_error_sources(plant, Cz @ x) + noise[:, k]
        z = np.where(steps > 0, np.floor(z / np.where(steps > 0, steps, 1.0) + 0.5) * steps, z)
        z = _used(plant, z)
        s = law.Cs @ xi + law.Ds @ z + law.Dsr @ r
        S[:, k] = s
        sw = np.tanh(s / law.phi) if mode == 1 else np.sign(s) if mode == 2 else np.zeros_like(s)
        f = law.Cc @ xi + law.Dz @ z + law.Dr @ r + law.Gs @ sw
        if law.friction_hat is not None:
            f = f + _friction(law.Cf @ xi + law.Df @ z + law.Dfr @ r, law.friction_hat)
        xi = law.Ac @ xi + law.Bz @ z + law.Br @ r
        F[:, k] = f
        i_cmd = np.clip(f / plant.force_per_amp, -i_lim, i_lim)
        I[:, k] = i_cmd
        fric = _friction(Cv @ x, plant.friction) if plant.friction is not None else np.zeros(2)
        x = plant.Ad @ x + plant.Bd @ np.concatenate([i_cmd, fric])
    return X, F, I, S, n
