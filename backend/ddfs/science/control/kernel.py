"""The compiled closed loop: one control period per iteration, plant and control law as matrices.

Per step k (shapes in :class:`~.plant.Plant` and :class:`~.law.ControlLaw`):

1. sensors: z = quantise(Cz x + e(x) + noise_k)   (round to each sensor's step where it is > 0), e the
   bench's error sources (:mod:`.error_sources`: a lead error on each encoder, the guideway's pitch on
   the interferometer), when a run has them
2. control: F = Cc xi + Dz z' + Dr r_k + Gs sw(S / phi) + F_hat(v_hat),
   S = Cs xi + Ds z' + Dsr r_k, v_hat = Cf xi + Df z' + Dfr r_k; xi <- Ac xi + Bz z' + Br r_k, with
   z' = S_fb z the readings the controller uses (the scale channels carry the encoders when the
   position loop is closed on them; :func:`pack` folds S_fb into the law's matrices)
3. drive: i_cmd = F / (2 pi k_t / lead), clipped to the current limit
4. plant: x <- Ad x + Bd [i_cmd; F_f(Cv x)], with the regularised Stribeck friction
   F_f(v) = tanh(v / v_eps) (F_C + (F_S - F_C) exp(-|v / v_s|^delta)) + F_v v  (eq. 20).

Everything constant is prepared once by :func:`pack`: Ad and Bd are the exact zero-order-hold
discretisation of the plant (matrix exponential, :func:`~.plant.build_plant`), and the control
law's eleven matrices are stacked into one. A step is then three small dense matrix-vector
products (:func:`~.simd.matvec`: sensors 8 x 7, law 24 x 23, plant 12 x 16), twelve tanh and
four exp side by side in vector lanes, and a handful of scalar operations; nothing is
allocated in the loop. The sizes are fixed (the largest plant and controller, zero-padded), so
that every loop has a constant trip count and LLVM unrolls and vectorises it.

All the working vectors and per-run constants live in one array ``w`` at the fixed offsets
below: LLVM then sees every load and store as a constant offset from one pointer, proves that
they do not overlap, and may reorder them (with one array per vector it must assume that each
store could change every later load). Values go from one stage to the next through ``w``, so a
stage stores vectors as wide as the next one loads them (:func:`~.simd.gather` fills the tanh
lanes): the processor forwards a load from one earlier store, but a vector load of lanes stored
one by one waits until those stores have reached the cache (about 9 % of a period when the
tanh lanes were copied lane by lane).

The exponentials are skipped where they cannot change a bit: tanh's below |x| = 0.625 and
beyond 22 (:func:`~.simd.tanh_without_exp`), the Stribeck term's where every friction lane is
past the p at which F_C + (F_S - F_C) e^-p rounds to F_C (:func:`_stribeck_reach`).

The outputs are time-major, shape (n_steps, k), so that one step writes contiguous memory; the
reference and the noise are read as the trajectory keeps them, shape (k, n_steps) (k streams
the processor prefetches, and no transposed copy of them). The loop stops at the first state
that is not finite or leaves the bounds ``limit`` and returns that step.

numba compiles it on first use, with LLVM's SLP vectoriser on (see :func:`closed_loop`), into a cache directory (:func:`configure_cache`; the jobs put it
in the data folder), so a fresh process loads the machine code instead of compiling it again.
The loop holds no Python objects and releases the GIL, so studies run it on several threads.
"""

from __future__ import annotations

import hashlib
import math
import os
import threading
import time
from typing import NamedTuple

import numba
import numpy as np

from ..errors import InvalidInput
from .law import SWITCHING
from .simd import EXP_NEG_ZERO, exp_neg, gather, matvec, tanh, tanh_needs_exp, tanh_without_exp

__all__ = ["closed_loop", "configure_cache", "compile_time_s", "loop", "pack", "outputs", "run", "LoopArguments",
           "LoopOutputs", "NX", "NXI", "NS"]

# Sizes: the largest plant (5 DOF, first-order current loops), controller state and sliding
# vector (ccsmc); smaller ones are zero-padded.
NX, NZ, NV, NXI, NR, NS = 12, 5, 2, 10, 8, 5
N_LAW_OUT, N_LAW_IN, N_SENS, N_PLANT_IN = 24, NXI + NR + NZ, 8, NX + 4
N_SENS_IN = 7  # sensors and axis velocities read x[0:7] only: the q (at most 5) and the axes' q' (the next 2)
N_TANH = 12  # S / phi (5), plant friction (2), friction compensation (2), spare (3)

# Working vectors in w. The law reads [xi; r; z] = w[W_XI:W_XI + 23] and writes
# [S; -; F_lin; v_hat; -; xi_next] = w[0:24] in place; the sensors write [z; v_axis] = w[W_Z:W_Z + 8];
# the plant reads [x; F_f; i_cmd] = w[W_X:W_X + 16] and writes x in place.
W_S, W_F, W_VH, W_XI, W_R, W_Z, W_V = 0, 8, 10, 14, 24, 32, 37
W_T = 40            # tanh lanes
W_X, W_FF, W_U = 52, 64, 66
W_FR = 68           # friction forces of the four friction lanes: plant y1, y2, compensation y1, y2
W_VF = 72           # their velocities
# Per-run constants in w.
P_INV = 76          # 1 / scale of each tanh lane: 1 / phi (4), 1 / v_eps (4), 1 / phi (1), 1 (3)
P_FC, P_FS, P_INV_VS, P_DELTA, P_FV = 88, 92, 96, 100, 104  # eq. 20 per friction lane (1 / v_s)
P_GS = 108          # Gs, 2 x NS, row-major
P_AMP, P_ILIM = 118, 120
P_LIMIT = 122       # |x| bounds, NX
P_Q = 134           # quantisation steps, NZ
P_PMAX = 139        # per friction lane: p beyond which e^-p no longer changes F_C + (F_S - F_C) e^-p
P_ERR = 143         # the sensor error lanes (encoder y1, encoder y2, interferometer), 5 each:
                    # offset, slope, amplitude, wavenumber, phase of e(p) = a + c p + A sin(k p + phase)
N_ERR = 3
W_SIZE = P_ERR + 5 * N_ERR

# The tanh lanes: S[0:4], the four friction lanes (plant y1, y2, compensation y1, y2: one
# aligned vector of four, read as one by the friction terms), S[4], and three spare lanes that
# read the law's zero rows S[5:8].
T_F, T_S4 = 4, 8
S_LANES = (0, 1, 2, 3, T_S4)
_FRICTION_VELOCITIES = (W_V, W_V + 1, W_VH, W_VH + 1)
_tanh_lanes = gather((W_S, W_S + 1, W_S + 2, W_S + 3) + _FRICTION_VELOCITIES + (W_S + 4, W_S + 5, W_S + 6, W_S + 7),
                     scale=P_INV)
_friction_velocities = gather(_FRICTION_VELOCITIES)

_lock = threading.Lock()
_compiled = None
_cache_dir: str | None = None
_compile_seconds: float | None = None


_inline = numba.njit(inline="always", error_model="numpy", fastmath={"contract"})


@_inline
def _s_lane(i):
    """The tanh lane of sliding variable i (:data:`S_LANES`)."""
    return i if i < 4 else T_S4


def loop(PT, OT, LT, w0, R, noise, has_noise, has_q, has_err, delta2, sw_mode, n_s, X, F, I, S, Y, w_end):
    """Run the loop (module docstring) from the packed arguments of :func:`pack`, writing the
    time-major outputs X (n, NX), F (n, 2), I (n, 2), S (n, n_s) and the true grating-scale
    readings Y (n, 2) (before noise and quantisation: what the errors are measured on), and the
    working vector where it stopped into w_end (W_SIZE,): passed as the next call's w0 (with the
    next steps of R and noise) it continues the run exactly, so a run may go in pieces into short
    buffers (:func:`~.simulation.simulate_metrics`). Returns the number of steps completed, or -1
    if an argument does not have the packed shape.

    The outputs after the packed arguments are :class:`LoopOutputs` (:func:`outputs`), and
    :func:`run` calls the loop with both. Each stage of a step is its own function, inlined into
    the loop by numba (``inline="always"``: one body, compiled with the loop's settings)."""
    n_steps = X.shape[0]
    if not _packed_shapes(PT, OT, LT, w0, R, noise, has_noise, n_s, X, F, I, S, Y, w_end):
        return -1
    w = w0.copy()
    for k in range(n_steps):
        if _record_state(w, X, k):
            _copy_work(w, w_end)
            return k
        _sensors(w, OT, noise, k, has_noise, has_q, has_err, Y)
        _control_law(w, LT, R, k)
        _switching(w, sw_mode)
        _friction_forces(w, delta2)
        _drives(w)
        _record_drives(w, F, I, S, k, n_s)
        # 4. plant: the currents come last in the sum
        matvec(w, W_X, PT, w, W_X, NX, N_PLANT_IN, 1)
    _copy_work(w, w_end)
    return n_steps


@_inline
def _packed_shapes(PT, OT, LT, w0, R, noise, has_noise, n_s, X, F, I, S, Y, w_end):
    """Whether the arguments have the shapes :func:`pack` and :func:`outputs` give them."""
    n_steps = X.shape[0]
    return not (PT.shape != (N_PLANT_IN, NX) or OT.shape != (NX, N_SENS) or LT.shape != (N_LAW_IN, N_LAW_OUT)
                or w0.shape[0] != W_SIZE or R.shape[0] != NR or R.shape[1] < n_steps or noise.shape[0] != NZ
                or (has_noise and noise.shape[1] < n_steps) or X.shape[1] != NX or F.shape[0] < n_steps
                or I.shape[0] < n_steps or S.shape[0] < n_steps or F.shape[1] != 2 or I.shape[1] != 2
                or S.shape[1] < n_s or n_s > NS or Y.shape[0] < n_steps or Y.shape[1] != 2
                or w_end.shape[0] != W_SIZE)


@_inline
def _copy_work(w, w_end):
    for j in range(W_SIZE):
        w_end[j] = w[j]


@_inline
def _record_state(w, X, k):
    """Write the plant state x into row k of X; nonzero when x is not finite or leaves its bounds."""
    # flags are summed as integers: a boolean 'or' becomes a chain of early exits LLVM cannot vectorise
    bad = 0
    for j in range(NX):
        X[k, j] = w[W_X + j]
    for j in range(NX):
        bad += 0 if abs(w[W_X + j]) <= w[P_LIMIT + j] else 1  # also catches NaN
    return bad


@_inline
def _sensors(w, OT, noise, k, has_noise, has_q, has_err, Y):
    """1. The readings z and the axis velocities the friction needs, into w[W_Z:W_Z + 8]; the true
    grating-scale readings into row k of Y."""
    # three partial sums: x arrives at once
    matvec(w, W_Z, OT, w, W_X, N_SENS, N_SENS_IN, 3)
    Y[k, 0], Y[k, 1] = w[W_Z + 2], w[W_Z + 3]
    if has_err:  # each encoder reads its nut less the screw's lead error there; the interferometer adds the rails' pitch
        p_stage = 0.5 * (w[W_Z + 2] + w[W_Z + 3])
        for j in range(N_ERR):
            p = w[W_Z + j] if j < 2 else p_stage
            o = P_ERR + 5 * j
            w[W_Z + (j if j < 2 else 4)] += w[o] + w[o + 1] * p + w[o + 2] * math.sin(w[o + 3] * p + w[o + 4])
    if has_noise:
        for i in range(NZ):
            w[W_Z + i] += noise[i, k]
    if has_q:
        for i in range(NZ):
            q = w[P_Q + i]
            w[W_Z + i] = np.floor(w[W_Z + i] / q + 0.5) * q if q > 0.0 else w[W_Z + i]


@_inline
def _control_law(w, LT, R, k):
    """2. The law's matrices on [xi; r_k; z] (xi and r are known early, z comes last in the sum),
    then tanh of the sliding variables and of the four friction lanes' velocities."""
    for j in range(NR):
        w[W_R + j] = R[j, k]
    matvec(w, 0, LT, w, W_XI, N_LAW_OUT, N_LAW_IN, 1)
    _tanh_lanes(w, W_T, w)
    _friction_velocities(w, W_VF, w)
    # tanh's exponential only when a lane needs it: the sliding variables stay well inside
    # the boundary layer and a moving axis saturates its friction's tanh
    need_exp = 0
    for i in range(N_TANH):
        need_exp += 1 if tanh_needs_exp(w[W_T + i]) else 0
    if need_exp:
        for i in range(N_TANH):
            w[W_T + i] = tanh(w[W_T + i])
    else:
        for i in range(N_TANH):
            w[W_T + i] = tanh_without_exp(w[W_T + i])


@_inline
def _switching(w, sw_mode):
    """The switching function of the sliding lanes: tanh(S / phi) as computed (1), sign(S) (2) or none (0)."""
    if sw_mode == 2:
        for i in range(NS):
            s = w[W_S + i]
            w[W_T + _s_lane(i)] = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    elif sw_mode == 0:
        for i in range(NS):
            w[W_T + _s_lane(i)] = 0.0


@_inline
def _friction_forces(w, delta2):
    """Eq. 20 on the four friction lanes (plant y1, y2, compensation y1, y2) into w[W_FR:W_FR + 4]."""
    for i in range(4):
        w[W_FR + i] = abs(w[W_VF + i]) * w[P_INV_VS + i]
    if delta2:  # the usual Gaussian Stribeck curve, without a call to pow
        for i in range(4):
            w[W_FR + i] = w[W_FR + i] * w[W_FR + i]
    else:
        for i in range(4):
            w[W_FR + i] = w[W_FR + i] ** w[P_DELTA + i]
    need_exp = 0
    for i in range(4):
        need_exp += 1 if w[W_FR + i] <= w[P_PMAX + i] else 0
    if need_exp:  # an axis near standstill: e^-p of eq. 20's Stribeck term
        for i in range(4):
            w[W_FR + i] = exp_neg(w[W_FR + i])
    else:
        for i in range(4):
            w[W_FR + i] = 0.0
    for i in range(4):
        w[W_FR + i] = (w[W_T + T_F + i] * (w[P_FC + i] + (w[P_FS + i] - w[P_FC + i]) * w[W_FR + i])
                       + w[P_FV + i] * w[W_VF + i])


@_inline
def _drives(w):
    """3. The drive forces F = F_lin + Gs sw + F_hat, the commanded currents clipped to the limit,
    and the plant's friction forces beside them in the plant's input [x; F_f; i_cmd]."""
    for i in range(2):
        f = w[W_F + i]
        for j in range(NS):
            f += w[P_GS + NS * i + j] * w[W_T + _s_lane(j)]
        f += w[W_FR + 2 + i]
        w[W_F + i] = f
        w[W_U + i] = min(max(f * w[P_AMP + i], -w[P_ILIM + i]), w[P_ILIM + i])
    w[W_FF], w[W_FF + 1] = w[W_FR], w[W_FR + 1]


@_inline
def _record_drives(w, F, I, S, k, n_s):
    """Row k of the forces, currents and sliding variables."""
    for i in range(2):
        F[k, i] = w[W_F + i]
        I[k, i] = w[W_U + i]
    for i in range(n_s):
        S[k, i] = w[W_S + i]


class LoopArguments(NamedTuple):
    """The compiled loop's arguments before its output buffers, in :func:`loop`'s order."""

    plant_matrix: np.ndarray     # PT: [x; F_f; i_cmd] -> x, (N_PLANT_IN, NX)
    sensor_matrix: np.ndarray    # OT: x -> [z; v_axis], (NX, N_SENS)
    law_matrix: np.ndarray       # LT: [xi; r; z] -> [S; F_lin; v_hat; xi_next], (N_LAW_IN, N_LAW_OUT)
    work: np.ndarray             # w0: the working vectors and per-run constants, (W_SIZE,)
    reference: np.ndarray        # R: (NR, n), read-only
    noise: np.ndarray            # (NZ, n), or (NZ, 1) of zeros without noise
    has_noise: bool
    quantised: bool
    sensor_errors: bool          # lead errors or a guideway pitch
    gaussian_stribeck: bool      # delta = 2 on every friction lane: the loop squares instead of calling pow
    switching: int               # law.SWITCHING
    n_sliding: int


def pack(plant, law, R: np.ndarray, noise: np.ndarray | None, x0: np.ndarray, xi0: np.ndarray,
         limit: np.ndarray) -> LoopArguments:
    """The loop's arguments before the outputs: matrices and constants in the kernel's layout.

    Parameters
    ----------
    plant : Plant
    law : ControlLaw
    R : numpy.ndarray
        Reference, shape (8, n) (:data:`~.trajectory.REFERENCE_ROWS`).
    noise : numpy.ndarray or None
        Sensor noise, shape (5, n); None: none.
    x0, xi0 : numpy.ndarray
        Initial plant and controller states.
    limit : numpy.ndarray
        Bounds on |x|, shape (n_state,).
    """
    nx, nxi, ns = plant.n_state, law.n_state, law.n_sliding
    if nx > NX or nxi > NXI or ns > NS:
        raise InvalidInput(f"the compiled loop takes at most {NX} plant states, {NXI} controller states and {NS} sliding "
                         f"variables, got {nx}, {nxi}, {ns}")
    PT = np.zeros((N_PLANT_IN, NX))
    PT[:nx, :nx] = plant.Ad.T
    PT[NX: NX + 2, :nx] = plant.Bd[:, 2:4].T  # friction
    PT[NX + 2:, :nx] = plant.Bd[:, :2].T      # currents
    OT = np.zeros((NX, N_SENS))
    OT[:nx, :NZ] = plant.state_sensor_matrix.T
    OT[:nx, NZ: NZ + NV] = plant.axis_velocity_matrix.T
    if np.any(OT[N_SENS_IN:]):
        raise InvalidInput(f"the compiled loop's sensors read the first {N_SENS_IN} plant states only; this plant's "
                         f"sensors read states {sorted(set(np.nonzero(OT)[0].tolist()))}")
    feedback = plant.errors.feedback_map()  # the readings the law uses, S_fb z
    LT = np.zeros((N_LAW_IN, N_LAW_OUT))
    for out, (X_, Z_, R_) in ((W_S, (law.Cs, law.Ds, law.Dsr)), (W_F, (law.Cc, law.Dz, law.Dr)),
                              (W_VH, (law.Cf, law.Df, law.Dfr)), (W_XI, (law.Ac, law.Bz, law.Br))):
        rows = slice(out, out + X_.shape[0])
        LT[:nxi, rows] = X_.T
        LT[NXI: NXI + NR, rows] = R_.T
        LT[NXI + NR:, rows] = (Z_ @ feedback).T
    w = np.zeros(W_SIZE)
    w[W_X: W_X + nx] = x0
    w[W_XI: W_XI + nxi] = xi0
    div = np.ones(N_TANH)
    div[list(S_LANES[:ns])] = law.phi
    # the four friction lanes: plant y1, y2, compensation y1, y2; no friction: zero forces with harmless
    # widths, and delta = 2, so that a law without compensation does not send the plant's lanes through pow
    lanes = [plant.friction, law.friction_hat]
    none = {"F_C": 0.0, "F_S": 0.0, "v_s": 1.0, "delta": 2.0, "F_v": 0.0, "v_eps": 1.0}
    col = {name: np.concatenate([np.full(2, default) if t is None else getattr(t, name) for t in lanes])
           for name, default in none.items()}
    div[T_F: T_F + 4] = col["v_eps"]
    w[P_INV: P_INV + N_TANH] = 1.0 / div
    for offset, name in ((P_FC, "F_C"), (P_FS, "F_S"), (P_DELTA, "delta"), (P_FV, "F_v")):
        w[offset: offset + 4] = col[name]
    w[P_INV_VS: P_INV_VS + 4] = 1.0 / col["v_s"]
    w[P_PMAX: P_PMAX + 4] = _stribeck_reach(col["F_C"], col["F_S"])
    Gs = np.zeros((2, NS))
    Gs[:, :ns] = law.Gs
    w[P_GS: P_GS + 2 * NS] = Gs.ravel()
    w[P_AMP: P_AMP + 2] = 1.0 / plant.force_per_amp
    w[P_ILIM: P_ILIM + 2] = np.inf if plant.current_limit_a is None else plant.current_limit_a
    w[P_LIMIT: P_LIMIT + NX] = np.inf
    w[P_LIMIT: P_LIMIT + nx] = limit
    steps = plant.sensors.steps(plant.rig)
    w[P_Q: P_Q + NZ] = steps
    has_err = plant.errors.sensor_errors_active
    if has_err:
        w[P_ERR: P_ERR + 5 * N_ERR] = plant.errors.sensor_lanes(plant.rig.lead).ravel()
    has_noise = noise is not None
    return LoopArguments(PT, OT, LT, w, _read_only(np.ascontiguousarray(R)),
                         np.ascontiguousarray(noise) if has_noise else np.zeros((NZ, 1)), has_noise,
                         bool(np.any(steps > 0)), has_err, bool(np.all(col["delta"] == 2.0)), SWITCHING[law.switching], ns)


def _stribeck_reach(F_C: np.ndarray, F_S: np.ndarray) -> np.ndarray:
    """Per friction lane, a p beyond which F_C + (F_S - F_C) e^-p rounds to F_C (eq. 20).

    Beyond it |F_S - F_C| e^-p is below an eighth of the spacing of doubles at F_C, so the
    Stribeck term is lost to rounding, with or without a fused multiply-add, and the loop skips
    the exponential without changing a bit: a moving axis is then past its Stribeck velocity
    already at a few v_s (p about 40 on the paper rig). At most 708, beyond which the loop's
    e^-p is 0 anyway (:func:`~.simd.exp_neg`; the reach where F_C = 0); -1 where F_S = F_C (no
    Stribeck term at all)."""
    d = np.abs(F_S - F_C)
    # an eighth, not a quarter: the logarithms' rounding and the loop's e^-p (2 ulp) put the
    # term up to a few ulp above the bound just beyond the reach, and a quarter of the spacing
    # is exactly where F_C - term rounds down when F_C is a power of two (the gap below is half)
    reach = np.log(8.0 * np.where(d > 0.0, d, 1.0)) - np.log(np.spacing(np.abs(F_C)))
    return np.where(d > 0.0, np.minimum(reach, EXP_NEG_ZERO), -1.0)


class LoopOutputs(NamedTuple):
    """The compiled loop's output buffers, in :func:`loop`'s order after :class:`LoopArguments`;
    time-major, n rows (the run's steps, or a piece of them)."""

    state: np.ndarray            # X: plant state x at each step, (n, NX) (the first n_state columns used)
    force: np.ndarray            # F: drive forces, (n, 2), N
    current: np.ndarray          # I: commanded (clipped) drive currents, (n, 2), A
    sliding: np.ndarray          # S: the sliding variables, (n, n_sliding)
    scales: np.ndarray           # Y: true grating-scale readings y1, y2 (before noise and quantisation), (n, 2), m
    work_end: np.ndarray         # w_end: the working vector where the loop stopped, (W_SIZE,)

    def head(self, n_steps: int) -> LoopOutputs:
        """The first ``n_steps`` rows of each buffer (views), and the same ``work_end``."""
        return LoopOutputs(*(a[:n_steps] for a in self[:-1]), self.work_end)


def outputs(n_steps: int, n_sliding: int) -> LoopOutputs:
    """Empty output buffers for a run of ``n_steps`` (:class:`LoopOutputs`)."""
    return LoopOutputs(np.empty((n_steps, NX)), np.empty((n_steps, 2)), np.empty((n_steps, 2)),
                       np.empty((n_steps, n_sliding)), np.empty((n_steps, 2)), np.empty(W_SIZE))


def run(args: LoopArguments, out: LoopOutputs) -> int:
    """The compiled :func:`loop` on ``args`` into ``out``: the number of steps completed (fewer
    than the buffers' rows where the state left its bounds), or -1 for a packing error."""
    return closed_loop()(*args, *out)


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
                    # numba checks only this file's time stamp; the folder names the sources the
                    # machine code comes from, so that a changed simd.py is compiled afresh
                    folder = os.path.join(_cache_dir, f"loop-{_source_digest()}")
                    os.makedirs(folder, exist_ok=True)
                    numba.config.CACHE_DIR = folder
                t0 = time.perf_counter()
                # contract: a * b + c as one fused multiply-add (one rounding instead of two)
                fn = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})(loop)
                # LLVM's SLP vectoriser, which numba leaves off by default (its pass builder reads the
                # setting when it compiles): it packs the step's short scalar runs (the four friction
                # lanes, the two drives, the output rows) into vector instructions: 5-6 % less time
                # per period of ccsmc (bench_control.py, 16 Dec 2026: 92 -> 86-88 ns), the same
                # results to the bit
                slp = numba.config.SLP_VECTORIZE
                numba.config.SLP_VECTORIZE = 1
                try:
                    _warm_up(fn)
                finally:
                    numba.config.SLP_VECTORIZE = slp
                _compile_seconds = time.perf_counter() - t0
                _compiled = fn
    return _compiled


def _source_digest() -> str:
    from . import simd

    digest = hashlib.sha256()
    for module in (__file__, simd.__file__):
        with open(module, "rb") as f:
            digest.update(f.read())
    return digest.hexdigest()[:16]


def compile_time_s() -> float | None:
    """Seconds the first :func:`closed_loop` call of this process took (compile or cache load)."""
    return _compile_seconds


def _read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view: the reference is always passed read-only (trajectories share theirs),
    since numba types writable and read-only arrays apart and compiles once per typing."""
    view = a.view()
    view.setflags(write=False)
    return view


def _warm_up(fn) -> None:
    """Compile for the argument types every simulation uses (a 0-step run of the packed shapes):
    the one typing real runs call, so that none of them compiles again (without the settings
    of :func:`closed_loop`)."""
    z = np.zeros
    fn(z((N_PLANT_IN, NX)), z((NX, N_SENS)), z((N_LAW_IN, N_LAW_OUT)), z(W_SIZE), _read_only(z((NR, 0))), z((NZ, 1)),
       False, False, False, True, 1, 0, *outputs(0, 0))
