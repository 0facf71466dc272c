"""The five controllers of the closed-loop simulation (the paper's CCSMC and NCCSMC of section 4,
and the PID, master-slave and cross-coupled baselines), designed on a *design rig* (which may
differ from the plant).

Measurements (:data:`.plant.SENSORS`): encoders e_i (the axis DOFs y1, y2), grating scales s_i
(stage along y at screw line i), optionally an interferometer for theta_gx. Velocities are
filtered backward differences (:meth:`.law.LawBuilder.velocity`). Gains are mass-normalised
(per second, per second squared) so that they carry over between rigs; the masses are the
design rig's.

``pid``
    Parallel uncoupled cascade per axis (the paper's strategy for Table 6): v_cmd,i = v_ref,i +
    K_p (y_ref,i - s_i); F_i = m_i [K_v (v_cmd,i - v_enc,i) + K_i integral(...)] + K_a m_i a_ref,i.
``master_slave``
    Axis y1 as ``pid``; axis y2 follows the master's *measured* scale s_1 and its velocity.
``cross_coupled``
    ``pid`` plus a cross-coupling gain on the synchronous error: v_cmd,1 += K_c (s_2 - s_1),
    v_cmd,2 -= K_c (s_2 - s_1).
``nccsmc``
    Cross-coupled SMC on the normal 2-DOF model (eq. 34-35): coordinates [y, theta_gz] from the
    scales with l1 = l2 = L/2, M = diag(D, J_gz), the guides' yaw stiffness, no friction model,
    no centre-of-gravity offset, no pitch; the two forces from the square input matrix
    [[1, 1], [-L/2, L/2]].
``ccsmc``
    The paper's dynamic-model-based CCSMC (eq. 23-29) on the five coordinates
    Y = [y1, y2, y, theta_gz, theta_gx] of the 5-DOF model (design rig's M, K, friction, X_g,
    Z_g); see :func:`allocation` for the mapping of the five-coordinate U onto two forces and
    :func:`measured_coordinates` for how Y (theta_gx included) is obtained from the sensors.

Both SMCs use S = lambda E + E' (eq. 24), E = Y - Y_ref, and

    U = M (Y''_ref - lambda E' - kappa sw(S / phi)) + K Y + F_hat(v),          (eq. 26-29)

which makes S' = -kappa sw(S / phi) on the model. The printed eq. 25-29 carry the opposite sign
on lambda M E' and on the switching term (eq. 25 writes E'' = Y''_ref - Y''); with those signs
the loop is unstable, see docs/paper-notes.md. kappa is given as an acceleration (m/s^2, the
printed kappa_i = M_ii kappa) and phi as a velocity (m/s); both are referred to the rim for
the rotations (kappa / (L/2) and phi / (L/2) for theta_gz, a/2 for theta_gx), so one pair of
numbers sets every coordinate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
import scipy.linalg

from ..errors import InvalidInput
from ..rig import AXES, RigParameters
from .law import ControlLaw, LawBuilder, stack
from .plant import FrictionTable, plant_matrices, system_matrices

__all__ = [
    "CONTROLLERS", "GainSpec", "ControllerSpec", "ControllerError", "design", "default_gains",
    "rigid_map", "allocation", "ALLOCATIONS", "axis_masses", "static_deflection", "measured_coordinates", "design_bandwidth",
]

# reference rows (trajectory.REFERENCE_ROWS): y1 y2 v1 v2 a1 a2 j1 j2
_POS, _VEL, _ACC, _JERK = (0, 1), (2, 3), (4, 5), (6, 7)


class ControllerError(InvalidInput):
    """Unknown controller or gain, or a gain value out of range; the message names it."""


# ------------------------------------------------------------------------------------
# Model-based pieces shared by the designs
# ------------------------------------------------------------------------------------


def rigid_map(rig: RigParameters) -> np.ndarray:
    """T (5, 3): q = T [y, theta_gz, theta_gx] with stiff screws (eq. 5 at the nuts).

    Nut i moves with its attachment point on the stage, y -/+ l_i theta_gz + Z_g theta_gx.
    """
    l1, l2, Z = rig.l1, rig.l2, rig.Z_g
    return np.array([[1.0, -l1, Z], [1.0, l2, Z], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


#: How a five-coordinate generalised force is split over the two drives (:func:`allocation`), the
#: first the default.
ALLOCATIONS = ("centre_of_gravity", "least_squares")


def allocation(M: np.ndarray, T: np.ndarray, b: np.ndarray, method: str = "centre_of_gravity") -> np.ndarray:
    """The 2 x 5 matrix A that maps a five-coordinate generalised force U onto the two motor forces.

    Two forces cannot realise an arbitrary U. In the stiff-screw reduction q = T r, r = [y,
    theta_gz, theta_gx], the motor forces f give the generalised forces T^T b f on r: eq. 16's
    F_e1 + F_e2, T_gz = F_e2 l2 - F_e1 l1 and T_gx = (F_e1 + F_e2) Z_g. The y and theta_gx rows
    both see f_1 + f_2: two drives on collinear screws cannot set the pitch torque apart from the
    feed force (section 2.1: the pitch errors "cannot be compensated by adjusting the driving
    forces of dual axis").

    ``"centre_of_gravity"`` (the default) drives at the centre of gravity: f meets the y and
    theta_gz rows of T^T U exactly, f = (T^T b)[:2]^-1 T[:, :2]^T U, so the rigid stage gets the
    feed force and the yaw torque it needs and pitch is left to the structure (the guides' k_bz
    take the torque (F_e1 + F_e2) Z_g). A rigid acceleration a along y gets f_1 + f_2 = m a with m
    the whole moving mass, at every Z_g.

    ``"least_squares"`` (kept for comparison) takes f = argmin || T^T (b f - U) ||^2_W,
    W = (T^T M T)^-1, the achieved acceleration of the stiff assembly as close to the demanded one
    as possible in the kinetic-energy norm. At Z_g = 0 it is the same split; at Z_g > 0 it trades
    feed force against a pitch torque the drives cannot control, and on the paper rig delivers
    22.7 % (Z_g = 150 mm) and 37.8 % (300 mm) less feed force than the rigid acceleration needs,
    at every X_g.

    Both return a U that the drives can realise exactly (U = b f) exactly.

    Returns
    -------
    numpy.ndarray
        Shape (2, n).
    """
    Br = T.T @ b
    if method == "centre_of_gravity":
        return np.linalg.solve(Br[:2], T[:, :2].T)
    if method == "least_squares":
        W = np.linalg.inv(T.T @ M @ T)
        return np.linalg.solve(Br.T @ W @ Br, Br.T @ W @ T.T)
    raise ControllerError(f"allocation must be one of {list(ALLOCATIONS)}, got {method!r}")


def axis_masses(rig: RigParameters, method: str = "centre_of_gravity") -> np.ndarray:
    """Mass (kg) each drive accelerates when the stiff stage translates along y, shape (2,).

    The allocation of M T [1, 0, 0] on the design rig's 5-DOF model: the nuts' own masses and
    the share of the stage at the centre of gravity (m_s l2 / L and m_s l1 / L); with the
    centre-of-gravity allocation they sum to the whole moving mass at every Z_g.
    """
    M, _ = system_matrices(rig)
    T = rigid_map(rig)
    return allocation(M, T, _nut_input(), method) @ (M @ T[:, 0])


def _nut_input() -> np.ndarray:
    b = np.zeros((5, 2))
    b[0, 0] = b[1, 1] = 1.0
    return b


def static_deflection(M: np.ndarray, K: np.ndarray, b: np.ndarray, A: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Q (5, 3): elastic deflection of the model per unit rigid acceleration r'' (quasi-static).

    The feed-forward forces f = A M T r'' accelerate the stage; in the accelerating frame the
    elastic coordinates settle at q_e = sum_{elastic r} phi_r phi_r^T b f / omega_r^2 (the
    screws stretch, the stage pitches by Z_g f / (a^2 k_bz) ...). Y_ref = T r + Q r'' is then a
    reference the model can follow without a steady error, where T r alone would make the
    controller fight the stretch the acceleration needs.
    """
    omega2, phi = scipy.linalg.eigh(K, M)
    elastic = omega2 > 1e-10 * omega2.max()
    phi_e = phi[:, elastic]
    return phi_e @ np.diag(1.0 / omega2[elastic]) @ phi_e.T @ b @ A @ M @ T


def measured_coordinates(rig: RigParameters, theta_gx_source: str = "model") -> np.ndarray:
    """P (5, 5): the five coordinates Y = P z from the sensors z = [e1, e2, s1, s2, theta_meas].

    y1, y2 are the encoders. The scales give s_i = y -/+ l_i theta_gz + Z_g theta_gx (eq. 5 at the
    screw lines), so theta_gz = (s2 - s1) / L and y = (l2 s1 + l1 s2) / L - Z_g theta_gx. Pitch:
    ``"interferometer"`` reads it; ``"model"`` (default, no extra sensor) takes the quasi-static
    pitch row of the 5-DOF model, a^2 k_bz theta_gx = Z_g (k_e1 (e1 - s1) + k_e2 (e2 - s2)): the
    screw stretch e_i - s_i is measured, since the scale sits on the screw line.
    """
    if theta_gx_source not in ("model", "interferometer"):
        raise ControllerError(f"theta_gx_source must be 'model' or 'interferometer', got {theta_gx_source!r}")
    L, l1, l2, Z = rig.L, rig.l1, rig.l2, rig.Z_g
    if theta_gx_source == "model":
        g = Z / (rig.a**2 * rig.k_bz)
        pitch = np.array([g * rig.k_e1, g * rig.k_e2, -g * rig.k_e1, -g * rig.k_e2, 0.0])
    else:
        pitch = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
    y = np.array([0.0, 0.0, l2 / L, l1 / L, 0.0]) - Z * pitch
    yaw = np.array([0.0, 0.0, -1.0 / L, 1.0 / L, 0.0])
    return np.vstack([[1.0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0], y, yaw, pitch])


def design_bandwidth(rig: RigParameters) -> float:
    """Lowest elastic natural frequency of the design rig's 5-DOF model, rad/s (sets default gains)."""
    M, K = system_matrices(rig)
    omega2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    return float(np.sqrt(omega2[omega2 > 1e-10 * omega2.max()][0]))


# ------------------------------------------------------------------------------------
# Gains
# ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GainSpec:
    name: str
    unit: str
    description: str
    default: Callable[[float], float]  # of the design rig's lowest elastic frequency, rad/s
    minimum: float = 0.0


# Defaults follow the design rig's lowest elastic mode omega_1 (48.4 Hz on the paper preset),
# so that they scale with the structure they must not excite. They were chosen on the paper
# preset by scanning the linearised closed loop (spectral radius) and the sinusoid of
# Fig. 18-19 over X_g in [-L/2, L/2] and Z_g in [0, 0.3 m]: the largest round fractions of
# omega_1 that keep every configuration stable with margin (docs/paper-notes.md, "Controller
# defaults"). The P-PI loops keep a velocity bandwidth of omega_1 / 3 and a position gain a
# quarter of that (the usual cascade ratio); the SMCs get lambda = omega_1 / 5 and a boundary
# layer whose linear-region gain kappa / phi is 0.8 omega_1, with kappa = 2 m/s^2 (about four
# times the acceleration the Table 1 friction difference between the axes can cause).
_VELOCITY_FILTER = GainSpec("velocity_filter_hz", "Hz", "cut-off of the first-order filter on every differentiated position",
                            lambda w1: 1000.0, 1e-3)
_PID_GAINS = (
    GainSpec("K_v", "1/s", "velocity-loop gain per unit axis mass (F = m K_v e_v)", lambda w1: w1 / 3.0),
    GainSpec("K_i", "1/s^2", "velocity-loop integral gain per unit axis mass", lambda w1: (w1 / 3.0) ** 2 / 4.0),
    GainSpec("K_p", "1/s", "position-loop gain (velocity command per metre of error)", lambda w1: w1 / 12.0),
    GainSpec("K_a", "", "acceleration feed-forward, fraction of m a_ref", lambda w1: 1.0),
    _VELOCITY_FILTER,
)
_CC_GAIN = GainSpec("K_c", "1/s", "cross-coupling gain on the synchronous error s2 - s1", lambda w1: w1 / 12.0)
_SMC_KAPPA = 2.0
_SMC_GAINS = (
    GainSpec("lambda", "1/s", "sliding-surface slope (eq. 24)", lambda w1: w1 / 5.0),
    GainSpec("kappa", "m/s^2", "switching gain as an acceleration at the rim (eq. 28)", lambda w1: _SMC_KAPPA),
    GainSpec("phi", "m/s", "boundary-layer width of tanh(S / phi) (eq. 28)", lambda w1: _SMC_KAPPA / (0.8 * w1), 1e-12),
    _VELOCITY_FILTER,
)


def _settings(spec: "ControllerSpec", rig: RigParameters, gains: Mapping | None) -> tuple[dict, dict]:
    gains = dict(gains or {})
    options = {}
    for key in [k for k in gains if k in spec.options]:
        options[key] = gains.pop(key)
    unknown = sorted(set(gains) - {g.name for g in spec.gains})
    if unknown:
        raise ControllerError(f"unknown gain {unknown[0]!r} for controller {spec.name!r}; its gains are "
                              f"{[g.name for g in spec.gains]} and options {sorted(spec.options)}")
    w1 = design_bandwidth(rig)
    out = {}
    for g in spec.gains:
        value = gains.get(g.name, g.default(w1))
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise ControllerError(f"gain {g.name} of {spec.name} must be a finite number ({g.unit}), got {value!r}")
        if value < g.minimum:
            raise ControllerError(f"gain {g.name} of {spec.name} must be >= {g.minimum} {g.unit}, got {value!r}")
        out[g.name] = float(value)
    for key, allowed in spec.options.items():
        value = options.get(key, allowed[0])
        if value not in allowed:
            raise ControllerError(f"option {key} of {spec.name} must be one of {list(allowed)}, got {value!r}")
        out[key] = value
    return out, {"omega_1_rad_s": w1}


# ------------------------------------------------------------------------------------
# Designs
# ------------------------------------------------------------------------------------


def _cascade(b: LawBuilder, g: dict, m: np.ndarray, y_ref, v_ref, s, v_enc, extra_v=None):
    """Per-axis P-PI cascade: returns the forces (2 rows)."""
    v_cmd = v_ref + g["K_p"] * (y_ref - s)
    if extra_v is not None:
        v_cmd = v_cmd + extra_v
    e_v = v_cmd - v_enc
    integ = b.integral("integ", e_v)
    return (g["K_v"] * e_v + g["K_i"] * integ) * m + b.ref(*_ACC) * (g["K_a"] * m)


def _pid(rig, g, dt, *, variant: str) -> ControlLaw:
    m = axis_masses(rig, g["allocation"])
    states = {"enc_prev": 2, "enc_v": 2, "integ": 2}
    if variant == "master_slave":
        states = {"enc_prev": 2, "enc_v": 2, "master_prev": 1, "master_v": 1, "integ": 2}
    b = LawBuilder(states, dt)
    enc = b.z([[1, 0, 0, 0, 0], [0, 1, 0, 0, 0]])
    s = b.z([[0, 0, 1, 0, 0], [0, 0, 0, 1, 0]])
    v_enc = b.velocity("enc", enc, g["velocity_filter_hz"])
    y_ref, v_ref = b.ref(*_POS), b.ref(*_VEL)
    extra = None
    if variant == "master_slave":
        s1 = b.z([[0, 0, 1, 0, 0]])
        v_s1 = b.velocity("master", s1, g["velocity_filter_hz"])
        y_ref = stack(y_ref.rows([0]), s1)
        v_ref = stack(v_ref.rows([0]), v_s1)
    elif variant == "cross_coupled":
        sync = b.z([[0, 0, -1, 1, 0]])
        extra = stack(sync, -sync) * g["K_c"]
    force = _cascade(b, g, m, y_ref, v_ref, s, v_enc, extra)
    return b.build(variant, g, force, notes={"axis_masses_kg": m.tolist()})


def _smc(b: LawBuilder, g: dict, *, P, R_pos, R_vel, R_acc, M, K, A, lengths, switching, friction_hat=None,
         axis_rows=None, names=(), P_vel=None) -> tuple:
    """Eq. 24-29 on coordinates c = P z (velocities from ``P_vel`` z when given)."""
    c = b.z(P)
    v = b.velocity("c", c if P_vel is None else b.z(P_vel), g["velocity_filter_hz"])
    E = c - b.r(R_pos)
    E_dot = v - b.r(R_vel)
    S = g["lambda"] * E + E_dot
    U = M @ (b.r(R_acc) - g["lambda"] * E_dot) + K @ c
    kappa = g["kappa"] / np.asarray(lengths)
    phi = g["phi"] / np.asarray(lengths)
    Gs = -A @ M @ np.diag(kappa)
    fv = v.rows(list(axis_rows)) if axis_rows is not None else None
    return A @ U, dict(sliding=S, Gs=Gs, phi=phi, switching=switching, friction_velocity=fv,
                       friction_hat=friction_hat, sliding_names=names)


def _friction_table(rig: RigParameters, v_eps: float) -> FrictionTable | None:
    """The design rig's per-axis resisting force model: eq. 20 plus the motor's viscous B
    reflected through the screw, B (2 pi / lead)^2 (the drive has to supply both)."""
    if rig.friction is None:
        return None
    reflected = [0.0, 0.0]
    if rig.motors is not None and rig.lead is not None:
        reflected = [rig.motors[a].B * (2.0 * np.pi / rig.lead) ** 2 for a in AXES]
    return FrictionTable.of(rig, v_eps, extra_viscous=reflected)


def _ccsmc(rig, g, dt) -> ControlLaw:
    M, K = system_matrices(rig)
    T, bn = rigid_map(rig), _nut_input()
    A = allocation(M, T, bn, g["allocation"])
    Q = static_deflection(M, K, bn, A, T)
    L = rig.L
    Rr = np.array([[rig.l2 / L, rig.l1 / L], [-1.0 / L, 1.0 / L], [0.0, 0.0]])  # axis refs -> [y, theta_gz, theta_gx]
    R_pos, R_vel, R_acc = np.zeros((5, 8)), np.zeros((5, 8)), np.zeros((5, 8))
    R_pos[:, _POS] = T @ Rr
    R_pos[:, _ACC] = Q @ Rr
    R_vel[:, _VEL] = T @ Rr
    R_vel[:, _JERK] = Q @ Rr
    R_acc[:, _ACC] = T @ Rr
    b = LawBuilder({"c_prev": 5, "c_v": 5}, dt)
    # friction compensation (eq. 26's -F_5) with the design rig's Stribeck model, on the encoder
    # velocities; its sign(v) is regularised like the plant's, at 10x the width, so that encoder
    # noise at standstill does not toggle it
    fr = _friction_table(rig, g["friction_v_eps"]) if g["friction_compensation"] == "on" else None
    force, extra = _smc(b, g, P=measured_coordinates(rig, g["theta_gx_source"]), R_pos=R_pos, R_vel=R_vel, R_acc=R_acc,
                        M=M, K=K, A=A, lengths=(1.0, 1.0, 1.0, L / 2.0, rig.a / 2.0), switching=g["switching"],
                        friction_hat=fr, axis_rows=(0, 1) if fr is not None else None,
                        names=("y1", "y2", "y", "theta_gz", "theta_gx"))
    return b.build("ccsmc", g, force, **extra, notes={"allocation_matrix": A.tolist(), "static_deflection": Q.tolist()})


def _nccsmc(rig, g, dt) -> ControlLaw:
    M2, K2, b2, _ = plant_matrices(rig, "two_dof")
    L = rig.L
    # the 2-DOF model ignores the centre of gravity (l1 = l2 = L/2) and the screws' elasticity,
    # so nut and stage are one body: positions from the scales, velocities from the encoders
    # (the usual dual-loop feedback; the scales' velocity acts through the screw springs and
    # destabilises the axial mode at any useful gain)
    P = np.array([[0.0, 0.0, 0.5, 0.5, 0.0], [0.0, 0.0, -1.0 / L, 1.0 / L, 0.0]])
    P_vel = np.array([[0.5, 0.5, 0.0, 0.0, 0.0], [-1.0 / L, 1.0 / L, 0.0, 0.0, 0.0]])
    Rr = np.array([[0.5, 0.5], [-1.0 / L, 1.0 / L]])
    R_pos, R_vel, R_acc = np.zeros((2, 8)), np.zeros((2, 8)), np.zeros((2, 8))
    R_pos[:, _POS], R_vel[:, _VEL], R_acc[:, _ACC] = Rr, Rr, Rr
    A = np.linalg.inv(b2)  # the axis forces f give the generalised force b2 f on [y, theta_gz]
    b = LawBuilder({"c_prev": 2, "c_v": 2}, dt)
    force, extra = _smc(b, g, P=P, R_pos=R_pos, R_vel=R_vel, R_acc=R_acc, M=M2, K=K2, A=A, lengths=(1.0, L / 2.0),
                        switching=g["switching"], names=("y", "theta_gz"), P_vel=P_vel)
    return b.build("nccsmc", g, force, **extra, notes={"allocation_matrix": A.tolist()})


@dataclass(frozen=True)
class ControllerSpec:
    name: str
    title: str
    gains: tuple[GainSpec, ...]
    build: Callable[[RigParameters, dict, float], ControlLaw]
    options: Mapping[str, tuple] = None  # option name -> allowed values, first is the default

    def __post_init__(self):
        object.__setattr__(self, "options", dict(self.options or {}))


_SMC_OPTIONS = {"switching": ("tanh", "sign", "none")}
_ALLOCATION_OPTIONS = {"allocation": ALLOCATIONS}
_FRICTION_V_EPS = GainSpec("friction_v_eps", "m/s", "width of tanh(v / v_eps) in the friction compensation",
                           lambda w1: 1e-3, 1e-9)

CONTROLLERS: dict[str, ControllerSpec] = {
    s.name: s for s in (
        ControllerSpec("pid", "parallel uncoupled P-PI", _PID_GAINS, lambda r, g, dt: _pid(r, g, dt, variant="pid"),
                       _ALLOCATION_OPTIONS),
        ControllerSpec("master_slave", "master-slave P-PI (y2 follows y1's scale)", _PID_GAINS,
                       lambda r, g, dt: _pid(r, g, dt, variant="master_slave"), _ALLOCATION_OPTIONS),
        ControllerSpec("cross_coupled", "cross-coupled P-PI", _PID_GAINS + (_CC_GAIN,),
                       lambda r, g, dt: _pid(r, g, dt, variant="cross_coupled"), _ALLOCATION_OPTIONS),
        ControllerSpec("nccsmc", "cross-coupled SMC on the normal 2-DOF model", _SMC_GAINS, _nccsmc, _SMC_OPTIONS),
        ControllerSpec("ccsmc", "dynamic-model-based CCSMC (eq. 23-29)", _SMC_GAINS + (_FRICTION_V_EPS,), _ccsmc,
                       {**_SMC_OPTIONS, **_ALLOCATION_OPTIONS, "theta_gx_source": ("model", "interferometer"),
                        "friction_compensation": ("on", "off")}),
    )
}


def _spec(name: str) -> ControllerSpec:
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise ControllerError(f"unknown controller {name!r}; choose one of {list(CONTROLLERS)}") from None


def default_gains(name: str, rig: RigParameters) -> dict:
    """The default gains and options of controller ``name`` on design rig ``rig``."""
    return _settings(_spec(name), rig, None)[0]


def design(name: str, rig: RigParameters, gains: Mapping | None = None, *, dt: float) -> ControlLaw:
    """Design controller ``name`` on the design rig ``rig``.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLERS`.
    rig : RigParameters
        The design rig (nominal model; the plant may differ).
    gains : mapping, optional
        Gain overrides and options (``{"lambda": 20, "switching": "sign"}``); defaults otherwise.
    dt : float
        Control period, s.

    Raises
    ------
    ControllerError
        Unknown controller, unknown gain, or a gain out of range.
    """
    spec = _spec(name)
    g, info = _settings(spec, rig, gains)
    law = spec.build(rig, g, dt)
    return ControlLaw(**{**law.__dict__, "notes": {**law.notes, **info}})
