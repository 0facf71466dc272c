"""One closed-loop run: plant rig, design rig, controller, trajectory -> time series and metrics.

Errors are measured where the paper measures them: the tracking error of axis i is the true
(noise-free) grating-scale position s_i minus y_ref,i, the synchronous error is s_2 - s_1
(Table 6-7, Fig. 18-21), the pitch error is theta_gx (Table 5). "avg" is the mean absolute
value (Tables 6-7), "max" the largest absolute value.

The metrics are summed over pieces of :data:`METRICS_CHUNK` steps (each piece's sum by numpy,
the pieces' sums one after another), in a full-output run as in :func:`simulate_metrics`, which
runs the loop piece by piece into buffers of that length and keeps no full-rate output: the two
give the same metrics to the bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..dynamics import default_corners, point_matrix
from ..errors import InvalidInput
from ..rig import RigParameters
from ..blas import single_threaded_blas
from .controllers import CONTROLLERS, ControllerError, default_gains, design
from .error_sources import NO_ERRORS, ErrorSources
from .kernel import LoopArguments, LoopOutputs, _read_only, outputs, pack
from .kernel import run as run_loop
from .law import ControlLaw
from .plant import SENSORS, Plant, build_plant
from .trajectory import Trajectory

__all__ = ["SimulationResult", "DivergenceError", "simulate", "simulate_metrics", "run", "closed_loop_matrix",
           "spectral_radius", "high_frequency_rms", "METRICS", "DRIVE_METRICS", "METRICS_CHUNK"]

#: Metric names of :meth:`SimulationResult.metrics`, all in m or rad.
METRICS = ("tracking_max_y1", "tracking_max_y2", "tracking_avg_y1", "tracking_avg_y2", "sync_max", "sync_avg",
           "pitch_max")

#: What the drives and the sliding layer did (``drives=True``): the largest current each drive was
#: asked for, |F_i| / (2 pi k_t / lead) before the current limit clips it (A); the RMS of the
#: current command after the limit (A); the largest |S_j| / phi_j of an SMC with tanh switching
#: (1: the sliding variables left the boundary layer of eq. 28; 0 for the other laws).
DRIVE_METRICS = ("current_peak_y1", "current_peak_y2", "current_rms_y1", "current_rms_y2", "sliding_ratio_max")

#: Steps per piece of the metrics' sums and of a metrics-only run (0.8 s at 10 kHz; the buffers
#: of a piece, 8192 x 19 doubles, stay in the second-level cache).
METRICS_CHUNK = 8192

#: Bounds on the state beyond which a run counts as diverged: |q| (m, rad), |q'| (m/s, rad/s), |i| (A).
_LIMITS = (10.0, 1e3, 1e6)


class DivergenceError(InvalidInput):
    """The closed loop diverged; the message names the step and, where it can, the gain."""

    def __init__(self, message: str, *, step: int, time_s: float, gain: str | None):
        super().__init__(message)
        self.step, self.time_s, self.gain = step, time_s, gain


@dataclass(frozen=True)
class SimulationResult:
    """Time series of one run (all SI), shape (n,) unless stated.

    Attributes
    ----------
    time : s
    reference : (2, n) y1_ref, y2_ref, m
    state : (n_state, n) plant state x = [q, q', (i)] at the start of each step
    scales : (2, n) true stage positions at the two screw lines, m
    force : (2, n) force demanded of each drive, N
    current : (2, n) motor currents, A (the command for an ideal current loop)
    sliding : (n_s, n) sliding variables S of an SMC (m/s or rad/s); (0, n) otherwise
    """

    plant: Plant
    law: ControlLaw
    trajectory: Trajectory
    time: np.ndarray
    reference: np.ndarray
    state: np.ndarray
    scales: np.ndarray
    force: np.ndarray
    current: np.ndarray
    sliding: np.ndarray
    info: dict = field(default_factory=dict)
    #: (2, n) current command after the limit, A (``current`` unless a current loop lags it)
    command: np.ndarray | None = None

    @property
    def _command(self) -> np.ndarray:
        return self.current if self.command is None else self.command

    @property
    def q(self) -> np.ndarray:
        """(n_dof, n) generalised coordinates of the plant, m and rad."""
        return self.state[: self.plant.n_dof]

    @property
    def tracking_error(self) -> np.ndarray:
        """(2, n) s_i - y_ref,i, m."""
        return self.scales - self.reference

    @property
    def sync_error(self) -> np.ndarray:
        """s_2 - s_1, m."""
        return self.scales[1] - self.scales[0]

    @property
    def theta_gx_dynamic(self) -> np.ndarray:
        """The model's pitch Delta theta_gx of eq. 33, rad (0 for the 2-DOF plant)."""
        dofs = self.plant.dofs
        return self.q[dofs.index("theta_gx")] if "theta_gx" in dofs else np.zeros_like(self.time)

    @property
    def theta_gx(self) -> np.ndarray:
        """The pitch an interferometer sees, theta_gx^0(y) + Delta theta_gx (eq. 33), rad: the
        dynamic pitch plus the guideway's own angle where the stage is (none by default)."""
        pitch = self.theta_gx_dynamic
        guide = self.plant.errors.guideway_pitch
        return pitch + guide.at(0.5 * (self.scales[0] + self.scales[1])) if guide.active else pitch

    @property
    def theta_gz(self) -> np.ndarray:
        return self.q[self.plant.dofs.index("theta_gz")]

    @property
    def stage_y(self) -> np.ndarray:
        return self.q[self.plant.dofs.index("y")]

    @property
    def axes(self) -> np.ndarray:
        """(2, n) axis positions y1, y2 (the nuts for ``paper``, the screw points for ``two_dof``)."""
        return self.plant.axis_input.T @ self.q

    def corners(self, corners: Mapping | None = None) -> dict[str, np.ndarray]:
        """Corner displacements (3, n) (u_x, u_y, u_z) of the stage corners (eq. 8-9), m."""
        rig = self.plant.rig
        corner_map = dict(corners) if corners is not None else default_corners(rig)
        return {name: point_matrix(rig, p, model=self.plant.model) @ self.q for name, p in corner_map.items()}

    def metrics(self, *, drives: bool = False) -> dict[str, float]:
        """:data:`METRICS` (and :data:`DRIVE_METRICS` with ``drives``), summed piece by piece
        (module docstring)."""
        acc = _Metrics()
        drive = _DriveMetrics(self.plant, self.law) if drives else None
        pitch = self.theta_gx
        for k0 in range(0, self.time.size, METRICS_CHUNK):
            piece = slice(k0, k0 + METRICS_CHUNK)
            acc.add(self.scales[:, piece], self.reference[:, piece], pitch[piece])
            if drive is not None:
                drive.add(self.force[:, piece].T, self._command[:, piece].T, self.sliding[:, piece].T)
        return {**acc.result(), **(drive.result() if drive is not None else {})}

    def channels(self) -> dict[str, np.ndarray]:
        """The run as ``sync_error`` dataset channels (SI): time, y1_ref, y1, y2_ref, y2, theta_gx, ..."""
        return {"time": self.time, "y1_ref": self.reference[0], "y1": self.scales[0], "y2_ref": self.reference[1],
                "y2": self.scales[1], "theta_gx": self.theta_gx, "theta_gz": self.theta_gz, "y": self.stage_y,
                "current_y1": self.current[0], "current_y2": self.current[1],
                "force_y1": self.force[0], "force_y2": self.force[1]}


class _Metrics:
    """Running maxima and sums of the errors (module docstring), fed one piece at a time."""

    def __init__(self):
        self.n = 0
        self.max = np.zeros(4)   # |e_1|, |e_2|, |s_2 - s_1|, |theta_gx|
        self.sum = [0.0, 0.0, 0.0]  # |e_1|, |e_2|, |s_2 - s_1|

    def add(self, scales: np.ndarray, reference: np.ndarray, pitch: np.ndarray) -> None:
        """``scales``, ``reference`` (2, m) and ``pitch`` (m,) of the piece's steps."""
        parts = (np.abs(scales[0] - reference[0]), np.abs(scales[1] - reference[1]), np.abs(scales[1] - scales[0]))
        for i, a in enumerate(parts):
            self.max[i] = max(self.max[i], a.max())
            self.sum[i] += float(a.sum())
        self.max[3] = max(self.max[3], np.abs(pitch).max())
        self.n += pitch.size

    def result(self) -> dict[str, float]:
        m, s, n = self.max, self.sum, self.n
        return {"tracking_max_y1": float(m[0]), "tracking_max_y2": float(m[1]),
                "tracking_avg_y1": s[0] / n, "tracking_avg_y2": s[1] / n,
                "sync_max": float(m[2]), "sync_avg": s[2] / n, "pitch_max": float(m[3])}


class _DriveMetrics:
    """Running maxima and sums of :data:`DRIVE_METRICS`, fed one piece at a time (time-major)."""

    def __init__(self, plant: Plant, law: ControlLaw):
        self.per_amp = 1.0 / plant.force_per_amp
        self.inv_phi = 1.0 / np.asarray(law.phi, dtype=float) if law.switching == "tanh" else None
        self.n = 0
        self.peak = np.zeros(2)
        self.square = [0.0, 0.0]
        self.sliding = 0.0

    def add(self, force: np.ndarray, command: np.ndarray, sliding: np.ndarray) -> None:
        """``force`` (m, 2) demanded, ``command`` (m, 2) after the limit, ``sliding`` (m, n_s)."""
        for i in range(2):
            self.peak[i] = max(self.peak[i], float(np.abs(force[:, i]).max()) * self.per_amp[i])
            c = np.ascontiguousarray(command[:, i])  # the same layout in both modes: the same sum to the bit
            self.square[i] += float(np.sum(c * c))
        if self.inv_phi is not None and sliding.shape[1]:
            self.sliding = max(self.sliding, float((np.abs(sliding) * self.inv_phi).max()))
        self.n += force.shape[0]

    def result(self) -> dict[str, float]:
        return {"current_peak_y1": float(self.peak[0]), "current_peak_y2": float(self.peak[1]),
                "current_rms_y1": float(np.sqrt(self.square[0] / self.n)),
                "current_rms_y2": float(np.sqrt(self.square[1] / self.n)), "sliding_ratio_max": self.sliding}


def _initial_state(plant: Plant, r0: np.ndarray) -> np.ndarray:
    """At rest with encoders and scales on the start of the reference (least squares)."""
    target = np.array([r0[0], r0[1], r0[0], r0[1]])
    q0 = np.linalg.lstsq(plant.sensor_matrix[:4], target, rcond=None)[0]
    x0 = np.zeros(plant.n_state)
    x0[: plant.n_dof] = q0
    return x0


def _limits(plant: Plant) -> np.ndarray:
    n = plant.n_dof
    lim = np.empty(plant.n_state)
    lim[:n], lim[n: 2 * n], lim[2 * n:] = _LIMITS
    return lim


def loop_arguments(plant: Plant, law: ControlLaw, trajectory: Trajectory, *, rng=None, initial_state=None,
                   allocate: bool = True) -> tuple[LoopArguments, LoopOutputs | None]:
    """Everything the compiled loop takes (:func:`.kernel.pack`), and its empty time-major output
    buffers for the whole run (:class:`~.kernel.LoopOutputs`; None without ``allocate``)."""
    for name, dt in (("controller", law.dt), ("trajectory", trajectory.dt)):
        if abs(dt - plant.dt) > 1e-12 * plant.dt:
            raise InvalidInput(f"the {name}'s period {dt!r} s differs from the plant's control period {plant.dt!r} s")
    R = trajectory.stacked()
    x0 = _initial_state(plant, R[:, 0]) if initial_state is None else np.array(initial_state, dtype=float)
    if x0.shape != (plant.n_state,):
        raise InvalidInput(f"initial_state must have shape ({plant.n_state},), got {x0.shape}")
    xi0 = law.initial_state(plant.readings(x0), R[:, 0])
    noise = plant.sensors.noise(trajectory.n_steps, rng) if any(plant.sensors.noise_std) else None
    args = pack(plant, law, R, noise, x0, xi0, _limits(plant))
    return args, (outputs(trajectory.n_steps, law.n_sliding) if allocate else None)


def closed_loop_matrix(plant: Plant, law: ControlLaw) -> np.ndarray:
    """The discrete closed loop linearised about rest, state [x; xi].

    Friction, quantisation and the current limit are left out; tanh(S / phi) is replaced by
    its slope S / phi (sign() has no slope and is left out as well).
    """
    amp = np.diag(1.0 / plant.force_per_amp)
    Cz = plant.errors.feedback_map() @ plant.state_sensor_matrix  # the readings the law uses
    Gs = law.Gs / law.phi if law.switching == "tanh" else np.zeros_like(law.Gs)
    Fx = (law.Dz + Gs @ law.Ds) @ Cz
    Fxi = law.Cc + Gs @ law.Cs
    Bu = plant.Bd[:, :2] @ amp
    top = np.hstack([plant.Ad + Bu @ Fx, Bu @ Fxi])
    bottom = np.hstack([law.Bz @ Cz, law.Ac])
    return np.vstack([top, bottom])


def spectral_radius(plant: Plant, law: ControlLaw) -> float:
    """Largest |eigenvalue| of :func:`closed_loop_matrix` (< 1: the linearised loop is stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(plant, law)))))


def _blame(plant: Plant, law: ControlLaw, design_rig: RigParameters, gains: Mapping | None) -> tuple[str | None, str]:
    """Name the gain that makes the linearised loop unstable, if one does."""
    rho = spectral_radius(plant, law)
    if rho <= 1.0 + 1e-9:
        return None, f"the linearised loop is stable (spectral radius {rho:.6f}); friction or saturation drove it away"
    given = {k: v for k, v in (gains or {}).items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    defaults = default_gains(law.name, design_rig)
    for name in given:
        trial = dict(given)
        trial[name] = defaults[name]
        if spectral_radius(plant, design(law.name, design_rig, {**(gains or {}), **trial}, dt=plant.dt)) <= 1.0 + 1e-9:
            return name, (f"gain {name} = {given[name]!r} makes the closed loop unstable (spectral radius {rho:.3f}); "
                          f"the default {defaults[name]:.6g} is stable")
    names = ", ".join(f"{k} = {v!r}" for k, v in given.items()) or "the default gains"
    return (next(iter(given)) if given else None), f"the closed loop is unstable with {names} (spectral radius {rho:.3f})"


def simulate(plant: Plant, law: ControlLaw, trajectory: Trajectory, *, rng: np.random.Generator | None = None,
             design_rig: RigParameters | None = None, gains: Mapping | None = None,
             initial_state: np.ndarray | None = None) -> SimulationResult:
    """Run ``law`` on ``plant`` along ``trajectory`` (one step per control period).

    Parameters
    ----------
    rng : numpy.random.Generator, optional
        Needed when the plant's sensors have noise.
    design_rig, gains : optional
        Only used to name the offending gain when the loop diverges.
    initial_state : numpy.ndarray, optional
        Plant state x at t = 0 (shape (n_state,)); default at rest on the reference's start.

    Raises
    ------
    ValueError
        Control periods of plant, law and trajectory that differ.
    DivergenceError
        The state left its bounds or became non-finite.
    """
    args, out = loop_arguments(plant, law, trajectory, rng=rng, initial_state=initial_state)
    _check_done(run_loop(args, out), trajectory.n_steps, plant, law, design_rig, gains)
    state = out.state[:, : plant.n_state].T
    current = state[2 * plant.n_dof:] if plant.has_current_state else out.current.T
    return SimulationResult(plant=plant, law=law, trajectory=trajectory, time=trajectory.time, reference=trajectory.position.copy(),
                            state=state, scales=out.scales.T, force=out.force.T, current=current, sliding=out.sliding.T,
                            info={"sensors": list(SENSORS)}, command=out.current.T)


def _check_done(done: int, n: int, plant: Plant, law: ControlLaw, design_rig, gains) -> None:
    """Raise what a loop that completed ``done`` of ``n`` steps means."""
    if done < 0:
        raise InvalidInput("the compiled loop refused its arguments (a packing error)")
    if done < n:
        t = done * plant.dt
        gain, why = _blame(plant, law, design_rig, gains) if design_rig is not None else (None, "")
        raise DivergenceError(f"the {law.name} loop diverged at t = {t:.4f} s (step {done}): {why}".rstrip(": "),
                              step=done, time_s=t, gain=gain)


def simulate_metrics(plant: Plant, law: ControlLaw, trajectory: Trajectory, *, rng: np.random.Generator | None = None,
                     design_rig: RigParameters | None = None, gains: Mapping | None = None,
                     initial_state: np.ndarray | None = None, drives: bool = False) -> dict[str, float]:
    """``simulate(...).metrics(drives=drives)`` to the bit, without full-rate outputs: the loop runs
    :data:`METRICS_CHUNK` steps at a time into buffers of that length, each piece continuing
    from the working vector the last one ended with, and the metrics take each piece as it
    comes (module docstring). For studies and tuning, which need the numbers and not the traces.
    Arguments and errors as :func:`simulate`; ``drives`` adds :data:`DRIVE_METRICS`."""
    args, _ = loop_arguments(plant, law, trajectory, rng=rng, initial_state=initial_state, allocate=False)
    n = trajectory.n_steps
    buffers = outputs(min(n, METRICS_CHUNK), law.n_sliding)
    guide = plant.errors.guideway_pitch
    pitch_row = plant.dofs.index("theta_gx") if "theta_gx" in plant.dofs else None
    reference = trajectory.position
    acc, work = _Metrics(), args.work
    drive = _DriveMetrics(plant, law) if drives else None
    for k0 in range(0, n, METRICS_CHUNK):
        m = min(METRICS_CHUNK, n - k0)
        piece = args._replace(work=work, reference=_read_only(np.ascontiguousarray(args.reference[:, k0:k0 + m])),
                              noise=np.ascontiguousarray(args.noise[:, k0:k0 + m]) if args.has_noise else args.noise)
        out = buffers.head(m)
        done = run_loop(piece, out)
        if done != m:  # refused (-1), or diverged at step k0 + done of the run
            _check_done(done if done < 0 else k0 + done, n, plant, law, design_rig, gains)
        scales = out.scales.T
        pitch = out.state[:, pitch_row] if pitch_row is not None else np.zeros(m)
        if guide.active:
            pitch = pitch + guide.at(0.5 * (scales[0] + scales[1]))
        acc.add(scales, reference[:, k0:k0 + m], pitch)
        if drive is not None:
            drive.add(out.force, out.current, out.sliding)
        work = out.work_end.copy()
    return {**acc.result(), **(drive.result() if drive is not None else {})}


def run(plant_rig: RigParameters, *, controller: str = "ccsmc", design_rig: RigParameters | None = None,
        gains: Mapping | None = None, trajectory: Trajectory, model: str = "paper", rng=None,
        plant_options: Mapping | None = None, errors: ErrorSources | None = None) -> SimulationResult:
    """Build plant and controller and simulate: the one-call entry point of the jobs.

    ``design_rig`` defaults to the plant rig (no mismatch); ``plant_options`` are keyword
    arguments of :func:`~.plant.build_plant` (friction, current loop, sensors ...); ``errors``
    the bench's error sources (:mod:`.error_sources`): the plant's sensors see its lead errors and
    guideway pitch, the controller its feedback source, and the design rig is put off from the
    plant's by its design-model fractions.
    """
    if controller not in CONTROLLERS:
        raise ControllerError(f"unknown controller {controller!r}; choose one of {list(CONTROLLERS)}")
    errors = errors or NO_ERRORS
    design_rig = errors.design_rig(design_rig or plant_rig)
    with single_threaded_blas():
        plant = build_plant(plant_rig, model=model, dt=trajectory.dt, errors=errors, **dict(plant_options or {}))
        law = design(controller, design_rig, gains, dt=trajectory.dt)
        return simulate(plant, law, trajectory, rng=rng, design_rig=design_rig, gains=gains)


def high_frequency_rms(signal: np.ndarray, dt: float, cutoff_hz: float) -> float:
    """RMS of the part of ``signal`` above ``cutoff_hz`` (ideal high-pass on the periodogram), same unit.

    Measures chattering: a sign() switching term toggles the current at the control rate,
    putting its energy near the Nyquist frequency; tanh with a boundary layer does not.
    """
    x = np.asarray(signal, dtype=float)
    spectrum = np.fft.rfft(x - x.mean())
    freq = np.fft.rfftfreq(x.size, dt)
    spectrum[freq <= cutoff_hz] = 0.0
    return float(np.sqrt(np.mean(np.fft.irfft(spectrum, n=x.size) ** 2)))
