"""Plain-NumPy per-step twin of the compiled loop (ddfs.science.control.kernel): the test oracle.

Written from the kernel's documented step, with numpy matrix products per step instead of
scalar loops, so that it shares no code with the compiled loop.
"""

from __future__ import annotations

import numpy as np

from ddfs.science.control.law import SWITCHING
from ddfs.science.control.simulation import _initial_state, _limits


def _friction(v: np.ndarray, table: np.ndarray) -> np.ndarray:
    F_C, F_S, v_s, delta, F_v, v_eps = table.T
    return np.tanh(v / v_eps) * (F_C + (F_S - F_C) * np.exp(-np.abs(v / v_s) ** delta)) + F_v * v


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
    xi = law.initial_state(Cz @ x, R[:, 0])
    X, F, I = np.zeros((plant.n_state, n)), np.zeros((2, n)), np.zeros((2, n))
    S = np.zeros((law.n_sliding, n))
    i_lim = np.inf if plant.current_limit_a is None else plant.current_limit_a
    mode = SWITCHING[law.switching]
    for k in range(n):
        X[:, k] = x
        if not np.all(np.abs(x) <= limit):
            return X, F, I, S, k
        r = R[:, k]
        z = Cz @ x + noise[:, k]
        z = np.where(steps > 0, np.floor(z / np.where(steps > 0, steps, 1.0) + 0.5) * steps, z)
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
