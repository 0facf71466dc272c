"""The closed-loop plant: the lumped DDFS model with damping, friction, servo drives and sensors.

Continuous dynamics (eq. 13-16 with damping, eq. 20 friction and the drives of eq. 34):

    M q'' + C q' + K q = sum_i b_i (F_i - F_f,i(b_i . q')),   F_i = (2 pi / lead) k_t i_i,

- M, K: the dynamics core's matrices (:func:`ddfs.science.dynamics.system_matrices`). For the
  ``paper`` model they are used as they are; b_i is the nut DOF y_i, where the screw drive
  pushes (eq. 16's F_e1, F_e2 act on q1, q2 and reach the stage through the screw springs).
  The ``two_dof`` model's screw springs tie the stage to *locked* motors (the modal model of
  eq. 34); a driven stage has no spring to ground along y, so its plant keeps only the guide
  springs (yaw stiffness a^2 k_bx) and b_i is the stage point x = -/+ L/2 where screw i acts.
- C: the rig's damping (modal ratios or Rayleigh, :mod:`ddfs.science.dynamics.frf`; 2 % when
  the rig has none) as C = M Phi diag(c_r) Phi^T M, plus each motor's viscous damping B
  reflected through the screw, B (2 pi / lead)^2, on b_i. The rotor inertia J enters through
  M where the rig's reading puts it there; it is not added a second time here.
- Friction F_f,i (eq. 20, per axis, on b_i) with sign(v) regularised as tanh(v / v_eps): a
  stuck axis is then a very stiff viscous damper of slope F_S / v_eps. Friction is held over
  each control period (it is evaluated at the start of the step), which is stable when the
  slope keeps dt F_S / (m_axis v_eps) below 1; v_eps is the larger of the requested value and
  that bound (:func:`friction_regularisation`), and reported.
- Current loop: ideal (i = i_cmd) or first order, tau i' = i_cmd - i. The command holds for a
  control period (zero-order hold: what the amplifier does with the card's current command).

Discretisation: the linear part is propagated exactly over one control period dt (matrix
exponential of the augmented system, zero-order hold on the current command and the friction
force). An undamped, unforced, frictionless plant therefore conserves its energy to rounding.

Sensors (:data:`SENSORS`): the motor encoders read y1, y2 (the axis DOFs of eq. 1), the
grating scales read the stage along y at the screw lines (x = -/+ L/2 in the plane of the
screw axes, :func:`ddfs.science.virtual_bench.sensors.scale_vector`), and a laser
interferometer reads theta_gx. Quantisation (encoder lead / 2^20, grating 0.1 um) and white
noise are options of :class:`SensorModel`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import scipy.linalg

from .. import dynamics
from ..dynamics import location_vector, point_matrix
from ..dynamics.frf import modal_damping_coefficients
from ..dynamics.model import check_model, mass_matrix, model_inputs, spring_layout
from ..errors import InvalidInput
from ..rig import AXES, RigParameters
from .error_sources import NO_ERRORS, ErrorSources

__all__ = [
    "CONTROL_PERIOD_S", "SENSORS", "GRATING_RESOLUTION_M", "ENCODER_BITS", "DEFAULT_V_EPS", "PlantError",
    "SensorModel", "Plant", "FrictionTable", "build_plant", "plant_matrices", "friction_regularisation",
    "system_matrices",
]

#: The paper's control period: the Beckhoff card and the current loop cycle at 0.1 ms (10 kHz).
CONTROL_PERIOD_S = 1e-4
#: Measurement vector z, in this order.
SENSORS: tuple[str, ...] = ("enc_y1", "enc_y2", "scale_y1", "scale_y2", "theta_gx")
GRATING_RESOLUTION_M = 1e-7  # 0.1 um (section 4.1.2)
ENCODER_BITS = 20
#: Requested width of the tanh regularisation of sign(v), m/s (raised to the stability bound).
DEFAULT_V_EPS = 1e-4


@dataclass(frozen=True)
class FrictionTable:
    """Each axis's friction as the loop evaluates it, eq. 20 with sign(v) regularised:

        F_f(v) = tanh(v / v_eps) (F_C + (F_S - F_C) exp(-|v / v_s|^delta)) + F_v v.

    Every field has shape (2,): axis y1, axis y2 (N, N, m/s, -, N s/m, m/s).
    """

    F_C: np.ndarray
    F_S: np.ndarray
    v_s: np.ndarray
    delta: np.ndarray
    F_v: np.ndarray
    v_eps: np.ndarray

    def __post_init__(self):
        for name in ("F_C", "F_S", "v_s", "delta", "F_v", "v_eps"):
            a = np.array(getattr(self, name), dtype=float).reshape(2)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @classmethod
    def of(cls, rig: RigParameters, v_eps: float, extra_viscous=(0.0, 0.0)) -> "FrictionTable":
        """The rig's eq. 20 per axis, with ``extra_viscous`` (N s/m) added to F_v."""
        f = [rig.friction[a] for a in AXES]
        return cls(F_C=[x.F_C for x in f], F_S=[x.F_S for x in f], v_s=[x.v_s for x in f], delta=[x.delta for x in f],
                   F_v=[x.F_v + e for x, e in zip(f, extra_viscous)], v_eps=[v_eps, v_eps])


class PlantError(InvalidInput):
    """A plant that cannot be built from the given rig (names the missing or bad field)."""


@dataclass(frozen=True)
class SensorModel:
    """Sensor resolution and noise.

    Attributes
    ----------
    quantise : bool
        Round the encoders to lead / 2^20 and the scales to 0.1 um (the interferometer is not
        quantised).
    noise_std : tuple of 5 float
        White-noise standard deviation of each sensor of :data:`SENSORS` (m, m, m, m, rad).
    """

    quantise: bool = False
    noise_std: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        std = tuple(float(s) for s in self.noise_std)
        if len(std) != len(SENSORS) or not all(np.isfinite(s) and s >= 0 for s in std):
            raise InvalidInput(f"noise_std must be {len(SENSORS)} values >= 0 for {list(SENSORS)}, got {self.noise_std!r}")
        object.__setattr__(self, "noise_std", std)

    def steps(self, rig: RigParameters) -> np.ndarray:
        """Quantisation step of each sensor (0: none), shape (5,)."""
        if not self.quantise:
            return np.zeros(len(SENSORS))
        enc = rig.lead / 2**ENCODER_BITS
        return np.array([enc, enc, GRATING_RESOLUTION_M, GRATING_RESOLUTION_M, 0.0])

    def noise(self, n_steps: int, rng: np.random.Generator | None) -> np.ndarray:
        """Noise samples, shape (5, n_steps); zeros without noise (``rng`` may then be None)."""
        std = np.asarray(self.noise_std)
        if not np.any(std > 0):
            return np.zeros((len(SENSORS), n_steps))
        if rng is None:
            raise InvalidInput("sensor noise needs a numpy.random.Generator (rng)")
        return rng.standard_normal((len(SENSORS), n_steps)) * std[:, None]


def friction_regularisation(F_S_max: float, axis_mass: float, dt: float, v_eps: float = DEFAULT_V_EPS) -> float:
    """Width v_eps (m/s) of tanh(v / v_eps), at least 2 dt F_S / m (stable explicit friction).

    Parameters
    ----------
    F_S_max : float
        Largest static friction of the axes, N.
    axis_mass : float
        Smallest mass an axis force accelerates on its own (the axis DOF's entry of M), kg.
    dt : float
        Control period, s.
    v_eps : float
        Requested width, m/s.
    """
    return max(float(v_eps), 2.0 * F_S_max * dt / axis_mass)


@dataclass(frozen=True)
class Plant:
    """A discretised closed-loop plant (see the module docstring).

    Attributes
    ----------
    rig : RigParameters
        The plant rig (its X_g, Z_g are the simulated configuration).
    model : {"paper", "two_dof"}
    dofs : tuple of str
    dt : float
        Control period, s.
    M, K, C : numpy.ndarray
        Shape (n, n): kg / kg m^2, N/m ..., N s/m ...
    axis_input : numpy.ndarray
        Shape (n, 2): generalised force of a unit force of axis i (column b_i).
    sensor_matrix : numpy.ndarray
        Shape (5, n): z = sensor_matrix @ q before quantisation and noise (:data:`SENSORS`).
    force_per_amp : numpy.ndarray
        Shape (2,): 2 pi k_t / lead, N/A (eq. 34).
    amplifier_gain : numpy.ndarray
        Shape (2,): k_a, A/V (Table 2), for the voltage command shown beside the current.
    current_time_constant_s : float
        0 for an ideal current loop.
    current_limit_a : float or None
    friction : FrictionTable or None
    A, B : numpy.ndarray
        Continuous state matrices, state x = [q, q', (i)], inputs [i_cmd (2), friction (2)].
    Ad, Bd : numpy.ndarray
        Their exact zero-order-hold discretisation over dt.
    sensors : SensorModel
    errors : ErrorSources
        The bench's error sources the sensors see (lead errors on the encoders, the guideway's
        pitch on the interferometer) and where the controllers' position feedback comes from.
    """

    rig: RigParameters
    model: str
    dofs: tuple[str, ...]
    dt: float
    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    axis_input: np.ndarray
    sensor_matrix: np.ndarray
    force_per_amp: np.ndarray
    amplifier_gain: np.ndarray
    current_time_constant_s: float
    current_limit_a: float | None
    friction: FrictionTable | None
    A: np.ndarray
    B: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    sensors: SensorModel = field(default_factory=SensorModel)
    errors: ErrorSources = NO_ERRORS

    @property
    def n_dof(self) -> int:
        return len(self.dofs)

    @property
    def n_state(self) -> int:
        return self.A.shape[0]

    @property
    def has_current_state(self) -> bool:
        return self.current_time_constant_s > 0.0

    @property
    def state_sensor_matrix(self) -> np.ndarray:
        """Shape (5, n_state): z from the full state."""
        out = np.zeros((len(SENSORS), self.n_state))
        out[:, : self.n_dof] = self.sensor_matrix
        return out

    @property
    def axis_velocity_matrix(self) -> np.ndarray:
        """Shape (2, n_state): axis velocities b_i . q' (the friction's argument)."""
        out = np.zeros((2, self.n_state))
        out[:, self.n_dof: 2 * self.n_dof] = self.axis_input.T
        return out

    def readings(self, x: np.ndarray) -> np.ndarray:
        """The controllers' readings of states ``x`` (shape (n_state, ...)) before noise and
        quantisation: the sensors with the error sources, through the feedback map."""
        z = self.state_sensor_matrix @ x
        if self.errors.sensor_errors_active:
            lanes = self.errors.sensor_lanes(self.rig.lead)
            where = (z[0], z[1], 0.5 * (z[2] + z[3]))
            for channel, p, (a, c, A, k, phase) in zip((0, 1, 4), where, lanes):
                z[channel] = z[channel] + a + c * p + A * np.sin(k * p + phase)
        return self.errors.feedback_map() @ z

    def energy(self, x: np.ndarray) -> np.ndarray:
        """Mechanical energy 0.5 q'^T M q' + 0.5 q^T K q of states ``x`` (shape (n_state, ...)), J."""
        n = self.n_dof
        q, v = x[:n], x[n: 2 * n]
        return 0.5 * np.einsum("i...,ij,j...->...", v, self.M, v) + 0.5 * np.einsum("i...,ij,j...->...", q, self.K, q)


@lru_cache(maxsize=256)
def system_matrices(rig: RigParameters, model: str = "paper") -> tuple[np.ndarray, np.ndarray]:
    """The dynamics core's M and K of ``rig`` (read-only), computed once per rig and model.

    One simulation asks for them three times (the plant, the controller design and its default
    gains), and a grid study's set-up runs under the GIL, so it is what the study's threads
    wait on.
    """
    M, K = dynamics.system_matrices(rig, model=model)
    for a in (M, K):
        a.setflags(write=False)
    return M, K


def _drive_constants(rig: RigParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if rig.motors is None or rig.lead is None:
        missing = [name for name, v in (("motors", rig.motors), ("lead", rig.lead)) if v is None]
        raise PlantError(f"the plant rig needs {' and '.join(missing)} for its servo drives (Table 2, eq. 34)")
    gain = 2.0 * np.pi / rig.lead
    force_per_amp = np.array([gain * rig.motors[a].k_t for a in AXES])
    damping = np.array([gain**2 * rig.motors[a].B for a in AXES])
    amplifier = np.array([rig.motors[a].k_a for a in AXES])
    return force_per_amp, damping, amplifier


def plant_matrices(rig: RigParameters, model: str = "paper") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """M, K, the axis input matrix (n, 2) and the sensor matrix (5, n) of a plant.

    ``paper``: the dynamics core's M and K; axes act on the nut DOFs. ``two_dof``: the
    dynamics core's M and the guide springs only (module docstring); axes act at x = -/+ L/2.
    """
    check_model(model)
    if model == "paper":
        M, K = system_matrices(rig, model="paper")
        n = M.shape[0]
        axis_input = np.zeros((n, 2))
        axis_input[0, 0] = axis_input[1, 1] = 1.0
        scales = [point_matrix(rig, (x, 0.0, 0.0))[1] for x in (-rig.L / 2.0, rig.L / 2.0)]
        sensors = np.vstack([axis_input.T, scales, location_vector(rig, "theta_gx")])
        return M, K, axis_input, sensors
    inputs = model_inputs(rig)
    M = mass_matrix(inputs, "two_dof")
    layout = spring_layout(inputs, "two_dof")
    K = np.zeros_like(M)
    for name, (stiffness, coef) in zip(layout.names, layout.springs):
        if not name.startswith("guide"):
            continue  # the screw springs of the modal model tie the stage to locked motors
        b = np.zeros(M.shape[0])
        for j, c in coef.items():
            b[j] = c
        K += float(stiffness) * np.outer(b, b)
    axis_input = np.column_stack([location_vector(rig, a, model="two_dof") for a in AXES])
    # a rigid 2-DOF stage: encoders and scales both read the screw points; no pitch DOF
    sensors = np.vstack([axis_input.T, axis_input.T, np.zeros(M.shape[0])])
    return M, K, axis_input, sensors


def _damping_matrix(rig: RigParameters, M: np.ndarray, K: np.ndarray) -> np.ndarray:
    omega2, phi = scipy.linalg.eigh(K, M)
    omega2 = np.where(omega2 > 1e-10 * omega2.max(), omega2, 0.0)
    c_r = modal_damping_coefficients(rig, np.sqrt(omega2))
    return M @ phi @ np.diag(c_r) @ phi.T @ M


def build_plant(rig: RigParameters, *, model: str = "paper", dt: float = CONTROL_PERIOD_S, friction: bool = True,
                v_eps: float = DEFAULT_V_EPS, current_time_constant_s: float = 0.0,
                current_limit_a: float | None = None, damping: bool = True,
                sensors: SensorModel | None = None, errors: ErrorSources | None = None) -> Plant:
    """Build and discretise the plant of ``rig`` (module docstring).

    Parameters
    ----------
    rig : RigParameters
        The plant rig; needs ``motors`` and ``lead`` (the drives), and ``friction`` when
        ``friction`` is True.
    model : {"paper", "two_dof"}
    dt : float
        Control period, s (the paper's 1e-4 s by default).
    friction : bool
        Apply each axis's Stribeck friction (eq. 20).
    v_eps : float
        Requested width of the sign(v) regularisation, m/s (raised to the stability bound).
    current_time_constant_s : float
        0: ideal current loop; > 0: first-order current loop with this time constant, s.
    current_limit_a : float, optional
        Saturation of the current command, A.
    damping : bool
        False drops both the structural and the motor damping (an undamped plant).
    sensors : SensorModel, optional
    errors : ErrorSources, optional
        Lead errors, guideway pitch and the feedback source (:mod:`.error_sources`; none by
        default). Its design-model part is not the plant's: :func:`~.simulation.run` applies it
        to the design rig.

    Returns
    -------
    Plant
    """
    if not (np.isfinite(dt) and dt > 0):
        raise PlantError(f"dt must be > 0 s, got {dt!r}")
    if not (np.isfinite(current_time_constant_s) and current_time_constant_s >= 0):
        raise PlantError(f"current_time_constant_s must be >= 0 s, got {current_time_constant_s!r}")
    if current_limit_a is not None and not (np.isfinite(current_limit_a) and current_limit_a > 0):
        raise PlantError(f"current_limit_a must be > 0 A, got {current_limit_a!r}")
    force_per_amp, motor_damping, amplifier = _drive_constants(rig)
    M, K, b, S = plant_matrices(rig, model)
    C = _damping_matrix(rig, M, K) + b @ np.diag(motor_damping) @ b.T if damping else np.zeros_like(M)
    fr = None
    if friction:
        if rig.friction is None:
            raise PlantError("the plant rig has no friction parameters (friction.y1, friction.y2); pass friction=False")
        axis_mass = min(float(b[:, i] @ M @ b[:, i]) for i in range(2)) if model == "paper" else float(M[0, 0]) / 2.0
        eps = friction_regularisation(max(rig.friction[a].F_S for a in AXES), axis_mass, dt, v_eps)
        fr = FrictionTable.of(rig, eps)
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    tau = float(current_time_constant_s)
    n_x = 2 * n + (2 if tau > 0 else 0)
    A = np.zeros((n_x, n_x))
    A[:n, n: 2 * n] = np.eye(n)
    A[n: 2 * n, :n] = -Minv @ K
    A[n: 2 * n, n: 2 * n] = -Minv @ C
    B = np.zeros((n_x, 4))
    drive = Minv @ b @ np.diag(force_per_amp)  # acceleration per ampere of each axis
    if tau > 0:
        A[n: 2 * n, 2 * n:] = drive
        A[2 * n:, 2 * n:] = -np.eye(2) / tau
        B[2 * n:, :2] = np.eye(2) / tau
    else:
        B[n: 2 * n, :2] = drive
    B[n: 2 * n, 2:] = -Minv @ b  # friction opposes: force -F_f on b_i
    # exact zero-order hold: expm of [[A, B], [0, 0]] dt
    aug = np.zeros((n_x + 4, n_x + 4))
    aug[:n_x, :n_x] = A * dt
    aug[:n_x, n_x:] = B * dt
    E = scipy.linalg.expm(aug)
    return Plant(rig=rig, model=model, dofs=check_model(model), dt=float(dt), M=M, K=K, C=C, axis_input=b,
                 sensor_matrix=S, force_per_amp=force_per_amp, amplifier_gain=amplifier,
                 current_time_constant_s=tau, current_limit_a=current_limit_a, friction=fr, A=A, B=B,
                 Ad=E[:n_x, :n_x], Bd=E[:n_x, n_x:], sensors=sensors or SensorModel(), errors=errors or NO_ERRORS)

