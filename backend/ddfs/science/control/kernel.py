"""The compiled closed loop: one control period per iteration, plant and control law as matrices.

Per step k (shapes in :class:`~.plant.Plant` and :class:`~.law.ControlLaw`):

1. sensors: z = quantise(Cz x + noise_k)   (round to each sensor's step where it is > 0)
2. control: F = Cc xi + Dz z + Dr r_k + Gs sw(S / phi) + F_hat(v_hat),
   S = Cs xi + Ds z + Dsr r_k, v_hat = Cf xi + Df z + Dfr r_k; xi <- Ac xi + Bz z + Br r_k
3. drive: i_cmd = F / (2 pi k_t / lead), clipped to the current limit
4. plant: x <- Ad x + Bd [i_cmd; F_f(Cv x)], with the regularised Stribeck friction
   F_f(v) = tanh(v / v_eps) (F_C + (F_S - F_C) exp(-|v / v_s|^delta)) + F_v v  (eq. 20).

Every per-step array (reference R, noise, outputs) is time-major, shape (n_steps, k), so that
one step reads and writes contiguous memory. The loop stops
at the first state that is not finite or leaves the bounds ``limit`` and returns that step.

numba compiles it on first use into a cache directory (:func:`configure_cache`; the jobs put it
in the data folder), so a fresh process loads the machine code instead of compiling it again.
The loop holds no Python objects and releases the GIL, so studies run it on several threads.
Matrices are passed as compressed sparse rows: the control laws and sensor maps are mostly zeros
(a velocity filter touches one coordinate), which makes a step 2-3x fewer multiplications.
"""

from __future__ import annotations

import math
import os
import threading
import time

import numpy as np

__all__ = ["closed_loop", "configure_cache", "compile_time_s", "loop", "compressed_rows"]

_lock = threading.Lock()
_compiled = None
_cache_dir: str | None = None
_compile_seconds: float | None = None


def loop(p_ptr, p_col, p_val, o_ptr, o_col, o_val, s_ptr, s_col, s_val, c_ptr, c_col, c_val,
         n_x, n_xi, fr, qstep, noise, limit, Gs, phi, sw_mode, frh, R, amp_per_newton, i_limit, x0, xi0, X, F, I, S):
    """Run the loop in place (module docstring). Returns the number of steps completed.

    The four matrices are compressed sparse rows (row pointer, column, value), acting on:

    - p: plant  [x_next]               = P [x; i_cmd; F_f]            (Ad, Bd)
    - o: sensors [z; v_axis]          = O x                          (Cz, Cv)
    - s: sliding S                     = Ls [xi; z; r]                (Cs, Ds, Dsr)
    - c: control [F_lin; v_hat; xi_next] = Lc [xi; z; r]             (Cc Dz Dr, Cf Df Dfr, Ac Bz Br)
    """
    n_s = Gs.shape[1]
    n_z = qstep.shape[0]
    n_r = R.shape[1]
    n_steps = X.shape[0]
    has_fr = fr.shape[0] == 2
    has_frh = frh.shape[0] == 2
    x = x0.copy()
    x_in = np.zeros(n_x + 4)            # [x; i_cmd; F_f]
    x_next = np.empty(n_x)
    sens = np.empty(n_z + 2)           # [z; v_axis]
    law_in = np.zeros(n_xi + n_z + n_r)  # [xi; z; r]
    law_in[:n_xi] = xi0
    law_out = np.empty(4 + n_xi)       # [F_lin; v_hat; xi_next]
    s = np.empty(n_s)
    for k in range(n_steps):
        for j in range(n_x):
            X[k, j] = x[j]
            if not (abs(x[j]) <= limit[j]):  # also catches NaN
                return k
        # 1. sensors (and the axis velocities the friction needs)
        for i in range(n_z + 2):
            acc = noise[k, i] if i < n_z else 0.0
            for t in range(o_ptr[i], o_ptr[i + 1]):
                acc += o_val[t] * x[o_col[t]]
            sens[i] = acc
        for i in range(n_z):
            zi = sens[i]
            if qstep[i] > 0.0:
                zi = math.floor(zi / qstep[i] + 0.5) * qstep[i]
            law_in[n_xi + i] = zi
        for j in range(n_r):
            law_in[n_xi + n_z + j] = R[k, j]
        # 2. control law
        for i in range(n_s):
            acc = 0.0
            for t in range(s_ptr[i], s_ptr[i + 1]):
                acc += s_val[t] * law_in[s_col[t]]
            s[i] = acc
        for i in range(4 + n_xi):
            acc = 0.0
            for t in range(c_ptr[i], c_ptr[i + 1]):
                acc += c_val[t] * law_in[c_col[t]]
            law_out[i] = acc
        for i in range(n_s):
            S[k, i] = s[i]
            if sw_mode == 1:
                s[i] = math.tanh(s[i] / phi[i])
            elif sw_mode == 2:
                s[i] = 1.0 if s[i] > 0.0 else (-1.0 if s[i] < 0.0 else 0.0)
            else:
                s[i] = 0.0
        for i in range(2):
            f = law_out[i]
            for j in range(n_s):
                f += Gs[i, j] * s[j]
            if has_frh:
                v = law_out[2 + i]
                p = abs(v) / frh[i, 2]
                p = p * p if frh[i, 3] == 2.0 else p ** frh[i, 3]
                f += math.tanh(v / frh[i, 5]) * (frh[i, 0] + (frh[i, 1] - frh[i, 0]) * math.exp(-p)) + frh[i, 4] * v
            F[k, i] = f
            # 3. drive
            cmd = f * amp_per_newton[i]
            if cmd > i_limit[i]:
                cmd = i_limit[i]
            elif cmd < -i_limit[i]:
                cmd = -i_limit[i]
            I[k, i] = cmd
            x_in[n_x + i] = cmd
        for i in range(n_xi):
            law_in[i] = law_out[4 + i]
        # 4. plant
        for i in range(2):
            ff = 0.0
            if has_fr:
                v = sens[n_z + i]
                p = abs(v) / fr[i, 2]
                p = p * p if fr[i, 3] == 2.0 else p ** fr[i, 3]
                ff = math.tanh(v / fr[i, 5]) * (fr[i, 0] + (fr[i, 1] - fr[i, 0]) * math.exp(-p)) + fr[i, 4] * v
            x_in[n_x + 2 + i] = ff
        for j in range(n_x):
            x_in[j] = x[j]
        for i in range(n_x):
            acc = 0.0
            for t in range(p_ptr[i], p_ptr[i + 1]):
                acc += p_val[t] * x_in[p_col[t]]
            x[i] = acc
    return n_steps


def compressed_rows(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Compressed sparse rows of ``A``: row pointer (n_rows + 1), columns and values of the non-zeros.

    Each output row then accumulates in a register: rows are independent chains the processor
    overlaps, where scattered ``out[row] += ...`` updates would wait on each other in memory.
    """
    A = np.asarray(A, dtype=np.float64)
    rows, cols = np.nonzero(A)
    ptr = np.zeros(A.shape[0] + 1, dtype=np.int64)
    np.add.at(ptr, rows + 1, 1)
    return np.cumsum(ptr), cols.astype(np.int64), np.ascontiguousarray(A[rows, cols])


def configure_cache(path: str | os.PathLike | None) -> None:
    """Where numba keeps the compiled loop (call before the first simulation of a process).

    ``None`` leaves numba's own choice (``NUMBA_CACHE_DIR``, else beside the source or in the
    user's cache directory).
    """
    global _cache_dir
    _cache_dir = None if path is None else os.fspath(path)


def closed_loop():
    """The compiled :func:`loop` (compiled or loaded from the cache on first call)."""
    global _compiled, _compile_seconds
    if _compiled is None:
        with _lock:
            if _compiled is None:
                import numba

                if _cache_dir is not None:
                    os.makedirs(_cache_dir, exist_ok=True)
                    numba.config.CACHE_DIR = _cache_dir
                t0 = time.perf_counter()
                fn = numba.njit(cache=True, nogil=True, error_model="numpy")(loop)
                _warm_up(fn)
                _compile_seconds = time.perf_counter() - t0
                _compiled = fn
    return _compiled


def compile_time_s() -> float | None:
    """Seconds the first :func:`closed_loop` call of this process took (compile or cache load)."""
    return _compile_seconds


def _warm_up(fn) -> None:
    """Compile for the argument types every simulation uses, on a consistent 2-state toy loop."""
    z = lambda *s: np.zeros(s)  # noqa: E731
    n_x, n_z, n_xi, n_s, n_r = 2, 5, 1, 1, 8
    P, O = compressed_rows(np.ones((n_x, n_x + 4)) * 0.1), compressed_rows(np.ones((n_z + 2, n_x)))
    Ls, Lc = compressed_rows(np.ones((n_s, n_xi + n_z + n_r))), compressed_rows(np.ones((4 + n_xi, n_xi + n_z + n_r)) * 0.0)
    fn(*P, *O, *Ls, *Lc, n_x, n_xi, z(0, 6), z(n_z), z(1, n_z), np.ones(n_x), z(2, n_s), np.ones(n_s), 1, z(0, 6),
       z(1, n_r), np.ones(2), np.ones(2), z(n_x), z(n_xi), z(1, n_x), z(1, 2), z(1, 2), z(1, n_s))
