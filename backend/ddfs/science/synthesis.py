"""Synthetic FRFs, impulse responses and impact-hammer records of a linear structure with known modes.

Used by the identification tests (a known answer to recover) and by the virtual test bench. Takes
plain matrices, so any model (the 5-DOF rig of eq. 13-16 included) can be fed in.

With mass-normalised modes ``phi_r`` (``phi^T M phi = I``, ``phi^T K phi = diag(omega_r^2)``) and
modal damping ratios ``zeta_r``, the receptance is (modal superposition, eq. 17-18 solved by
eigen-decomposition)::

    H(omega) = sum_r phi_r phi_r^T / (omega_r^2 - omega^2 + 2j zeta_r omega_r omega)

Each elastic mode is written in pole/residue form, ``1 / (s^2 + 2 zeta w s + w^2) =
A / (s - lam) + A* / (s - lam*)`` with ``lam = -zeta w + j w sqrt(1 - zeta^2)`` and
``A = 1 / (2j w_d)``, so responses to half-sine force pulses are evaluated in closed form
(no time stepping): the time records are exact at every sample. Rigid-body modes (``omega_r = 0``)
are integrated exactly too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Sequence

import numpy as np
import scipy.linalg

from ddfs.science.errors import InvalidInput
from ddfs.science.measurement import Measurement

ResponseKind = Literal["receptance", "mobility", "accelerance"]
_POWER = {"receptance": 0, "mobility": 1, "accelerance": 2}
RIGID_BODY_TOL_RAD_S = 1e-6


class SynthesisError(InvalidInput):
    """Invalid arguments for synthesis."""


@dataclass(frozen=True)
class ModalModel:
    """Real (normal) modes of a proportionally damped structure.

    Attributes
    ----------
    natural_frequencies_hz : numpy.ndarray
        Shape ``(n_modes,)``, undamped natural frequencies in Hz (0 for rigid-body modes).
    damping_ratios : numpy.ndarray
        Shape ``(n_modes,)``, viscous modal damping ratios (fraction of critical).
    mode_shapes : numpy.ndarray
        Shape ``(n_dof, n_modes)``, mass normalised (``phi^T M phi = I``).
    """

    natural_frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    mode_shapes: np.ndarray

    def __post_init__(self) -> None:
        f = np.asarray(self.natural_frequencies_hz, dtype=np.float64)
        z = np.asarray(self.damping_ratios, dtype=np.float64)
        phi = np.asarray(self.mode_shapes, dtype=np.float64)
        if f.ndim != 1 or z.shape != f.shape or phi.ndim != 2 or phi.shape[1] != f.shape[0]:
            raise SynthesisError(
                f"inconsistent shapes: frequencies {f.shape}, damping {z.shape}, mode shapes {phi.shape}"
            )
        if np.any(f < 0):
            raise SynthesisError(f"natural frequencies must be >= 0 Hz, got {f}")
        if np.any((z < 0) | (z >= 1)):
            raise SynthesisError(f"damping ratios must be in [0, 1) (underdamped), got {z}")
        object.__setattr__(self, "natural_frequencies_hz", f)
        object.__setattr__(self, "damping_ratios", z)
        object.__setattr__(self, "mode_shapes", phi)

    @property
    def n_dof(self) -> int:
        return int(self.mode_shapes.shape[0])

    @property
    def poles(self) -> np.ndarray:
        """Continuous-time poles ``-zeta w + j w sqrt(1 - zeta^2)`` (rad/s), upper half plane."""
        w = 2 * np.pi * self.natural_frequencies_hz
        z = self.damping_ratios
        return -z * w + 1j * w * np.sqrt(1 - z**2)

    def to_dict(self) -> dict[str, Any]:
        return {
            "natural_frequencies_hz": self.natural_frequencies_hz.tolist(),
            "damping_ratios": self.damping_ratios.tolist(),
            "mode_shapes": self.mode_shapes.tolist(),
        }


def modal_model_from_mk(M: np.ndarray, K: np.ndarray, damping_ratios: float | Sequence[float]) -> ModalModel:
    """Normal modes of ``M q'' + K q = F`` (eq. 16-17) with modal damping added.

    Parameters
    ----------
    M, K : array_like
        Shape ``(n, n)``, symmetric; ``M`` positive definite (kg, kg m^2), ``K`` positive
        semi-definite (N/m, N m/rad).
    damping_ratios : float or sequence of float
        One ratio for all modes or one per mode (ascending frequency order).

    Returns
    -------
    ModalModel
    """
    M = np.asarray(M, dtype=np.float64)
    K = np.asarray(K, dtype=np.float64)
    if M.ndim != 2 or M.shape[0] != M.shape[1] or K.shape != M.shape:
        raise SynthesisError(f"M and K must be square and of one shape, got {M.shape} and {K.shape}")
    for name, A in (("M", M), ("K", K)):
        if not np.allclose(A, A.T, rtol=1e-10, atol=1e-12 * np.abs(A).max()):
            raise SynthesisError(f"{name} must be symmetric")
    eigenvalues, shapes = scipy.linalg.eigh(K, M)  # mass normalised: shapes.T @ M @ shapes = I
    scale = max(float(np.abs(eigenvalues).max()), 1.0)
    if np.any(eigenvalues < -1e-9 * scale):
        raise SynthesisError(f"K is not positive semi-definite: eigenvalues {eigenvalues}")
    omega = np.sqrt(np.clip(eigenvalues, 0.0, None))
    omega[omega < RIGID_BODY_TOL_RAD_S * np.sqrt(scale)] = 0.0
    zeta = np.broadcast_to(np.asarray(damping_ratios, dtype=np.float64), omega.shape).copy()
    return ModalModel(omega / (2 * np.pi), zeta, shapes)


def _indices(idx: int | Sequence[int] | None, n_dof: int, role: str) -> np.ndarray:
    out = np.arange(n_dof) if idx is None else np.atleast_1d(np.asarray(idx, dtype=int))
    if out.ndim != 1 or np.any(out < 0) or np.any(out >= n_dof):
        raise SynthesisError(f"{role} DOF indices {idx!r} outside 0..{n_dof - 1}")
    return out


def synthesize_frf(
    model: ModalModel,
    frequency_hz: np.ndarray,
    *,
    outputs: int | Sequence[int] | None = None,
    inputs: int | Sequence[int] | None = None,
    kind: ResponseKind = "receptance",
) -> np.ndarray:
    """FRF matrix by modal superposition.

    Parameters
    ----------
    model : ModalModel
    frequency_hz : array_like
        Shape ``(n_f,)``, Hz; 0 is allowed unless the model has a rigid-body mode and ``kind`` is
        receptance or mobility (infinite there).
    outputs, inputs : int or sequence of int, optional
        Response and excitation DOF indices (default all).
    kind : {'receptance', 'mobility', 'accelerance'}
        Displacement, velocity or acceleration per force.

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(n_out, n_in, n_f)``.
    """
    if kind not in _POWER:
        raise SynthesisError(f"kind must be one of {tuple(_POWER)}, got {kind!r}")
    out_idx = _indices(outputs, model.n_dof, "output")
    in_idx = _indices(inputs, model.n_dof, "input")
    omega = 2 * np.pi * np.asarray(frequency_hz, dtype=np.float64)
    wr = 2 * np.pi * model.natural_frequencies_hz
    zr = model.damping_ratios
    power = _POWER[kind]
    jw = 1j * omega[None, :]
    rigid = (wr == 0)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        elastic = jw**power / (wr[:, None] ** 2 - omega[None, :] ** 2 + 2j * zr[:, None] * wr[:, None] * omega[None, :])
        # Rigid-body receptance 1 / (jw)^2 times (jw)^p, written so accelerance stays finite at 0 Hz.
        free = np.ones_like(jw) if power == 2 else jw ** (power - 2)
    modal = np.where(rigid, free, elastic)
    participation = model.mode_shapes[out_idx][:, None, :] * model.mode_shapes[in_idx][None, :, :]  # (o, i, r)
    return np.einsum("oir,rf->oif", participation, modal)


def impulse_response(
    model: ModalModel,
    time_s: np.ndarray,
    *,
    outputs: int | Sequence[int] | None = None,
    inputs: int | Sequence[int] | None = None,
    kind: Literal["displacement", "velocity"] = "displacement",
) -> np.ndarray:
    """Unit-impulse response ``h(t)`` (inverse Fourier transform of the receptance or mobility).

    ``h(t) = sum_r phi_r phi_r^T exp(-zeta w t) sin(w_d t) / w_d`` for elastic modes and
    ``phi_r phi_r^T t`` for rigid-body modes (displacement); velocity is its time derivative.
    The acceleration response to an ideal impulse holds a Dirac term and is not returned.

    Returns
    -------
    numpy.ndarray
        Shape ``(n_out, n_in, n_t)``; m/(N s) for displacement, m/(N s^2) for velocity; 0 for t < 0.
    """
    out_idx = _indices(outputs, model.n_dof, "output")
    in_idx = _indices(inputs, model.n_dof, "input")
    t = np.asarray(time_s, dtype=np.float64)
    lam = model.poles
    rigid = model.natural_frequencies_hz == 0
    modal = np.zeros((lam.shape[0], t.shape[0]))
    tp = np.clip(t, 0.0, None)
    for r, s in enumerate(lam):
        if rigid[r]:
            modal[r] = tp if kind == "displacement" else (t >= 0).astype(float)
            continue
        residue = 1.0 / (2j * s.imag)
        base = np.exp(np.outer([s], tp))[0]
        modal[r] = 2 * np.real(residue * (base if kind == "displacement" else s * base))
    modal[:, t < 0] = 0.0
    participation = model.mode_shapes[out_idx][:, None, :] * model.mode_shapes[in_idx][None, :, :]
    return np.einsum("oir,rt->oit", participation, modal)


def half_sine_response(
    model: ModalModel,
    time_s: np.ndarray,
    *,
    start_s: float,
    duration_s: float,
    amplitude_n: float,
    input_dof: int,
    outputs: int | Sequence[int] | None = None,
    kind: Literal["displacement", "velocity", "acceleration"] = "acceleration",
) -> np.ndarray:
    """Exact response to one half-sine force pulse ``F(t) = a sin(pi (t - t0) / T)`` on ``[t0, t0 + T]``.

    Per elastic mode, ``z' = lam z + F`` has the closed form
    ``z(t) = sum_{mu = +-j pi/T} (+-a / 2j) exp(lam t') (exp((mu - lam) c) - 1) / (mu - lam)``,
    ``t' = t - t0``, ``c = min(t', T)``; the modal coordinate is ``q = 2 Re(A z)``, its velocity
    ``2 Re(A lam z)`` and its acceleration ``2 Re(A lam^2 z) + F``. Rigid-body modes integrate
    ``q'' = F`` twice in closed form.

    Returns
    -------
    numpy.ndarray
        Shape ``(n_out, n_t)``; m, m/s or m/s^2 for forces in N and a mass-normalised model.
    """
    if duration_s <= 0:
        raise SynthesisError(f"pulse duration must be > 0 s, got {duration_s}")
    out_idx = _indices(outputs, model.n_dof, "output")
    in_idx = _indices(input_dof, model.n_dof, "input")
    t = np.asarray(time_s, dtype=np.float64) - start_s
    active = t >= 0
    tp = np.where(active, t, 0.0)
    c = np.minimum(tp, duration_s)
    big_omega = np.pi / duration_s
    force = np.where(active & (t <= duration_s), amplitude_n * np.sin(big_omega * c), 0.0)
    modal = np.zeros((model.poles.shape[0], t.shape[0]))
    for r, lam in enumerate(model.poles):
        if model.natural_frequencies_hz[r] == 0:
            # q'' = F: closed-form single and double integrals of the half sine.
            during = tp <= duration_s
            q = np.where(during, tp / big_omega - np.sin(big_omega * tp) / big_omega**2, (2 * tp - duration_s) / big_omega)
            v = np.where(during, (1 - np.cos(big_omega * tp)) / big_omega, 2 / big_omega)
            values = {"displacement": q, "velocity": v, "acceleration": force / amplitude_n}[kind]
            modal[r] = amplitude_n * values * active
            continue
        z = np.zeros(t.shape[0], dtype=np.complex128)
        for sign in (1.0, -1.0):
            mu = sign * 1j * big_omega
            # exp(lam t') (exp((mu - lam) c) - 1) = exp(mu c + lam (t' - c)) - exp(lam t'): no overflow.
            z += (sign * amplitude_n / 2j) * (np.exp(mu * c + lam * (tp - c)) - np.exp(lam * tp)) / (mu - lam)
        residue = 1.0 / (2j * lam.imag)
        if kind == "displacement":
            modal[r] = 2 * np.real(residue * z)
        elif kind == "velocity":
            modal[r] = 2 * np.real(residue * lam * z)
        else:
            modal[r] = 2 * np.real(residue * lam**2 * z) + force
        modal[r, ~active] = 0.0
    participation = model.mode_shapes[out_idx] * model.mode_shapes[in_idx[0]][None, :]  # (o, r)
    return participation @ modal


@dataclass(frozen=True)
class HammerRecord:
    """A synthetic impact test record.

    Attributes
    ----------
    sample_rate_hz : float
    force_n : numpy.ndarray
        Shape ``(n_t,)``, hammer force in N (noise and clipping applied).
    responses : numpy.ndarray
        Shape ``(n_out, n_t)``, responses (m/s^2 for acceleration) with noise and clipping.
    hit_times_s : numpy.ndarray
        Start time of every pulse in s, double-hit pulses included.
    hit_amplitudes_n : numpy.ndarray
        Peak force of every pulse in N.
    force_name : str
    response_names : tuple of str
    """

    sample_rate_hz: float
    force_n: np.ndarray
    responses: np.ndarray
    hit_times_s: np.ndarray
    hit_amplitudes_n: np.ndarray
    force_name: str = "force"
    response_names: tuple[str, ...] = field(default=())

    @property
    def time_s(self) -> np.ndarray:
        return np.arange(self.force_n.shape[0]) / self.sample_rate_hz

    def to_measurement(self) -> Measurement:
        arrays = {"time": self.time_s, self.force_name: self.force_n}
        arrays.update(dict(zip(self.response_names, self.responses)))
        return Measurement.from_arrays(
            arrays,
            units={"time": "s", self.force_name: "N"},
            sample_rate=self.sample_rate_hz,
            meta={"synthetic": True, "hit_times_s": self.hit_times_s.tolist()},
        )


def synthesize_hammer_record(
    model: ModalModel,
    *,
    sample_rate_hz: float,
    duration_s: float,
    input_dof: int,
    output_dofs: Sequence[int],
    rng: np.random.Generator,
    n_hits: int = 5,
    first_hit_s: float = 0.05,
    hit_interval_s: float | None = None,
    pulse_duration_s: float = 1e-3,
    amplitude_n: float = 100.0,
    amplitude_spread: float = 0.2,
    double_hit: tuple[int, float, float] | None = None,
    noise_percent: float = 1.0,
    kind: Literal["displacement", "velocity", "acceleration"] = "acceleration",
    clip_levels: dict[str, float] | None = None,
    force_name: str = "force",
    response_names: Sequence[str] | None = None,
) -> HammerRecord:
    """Impact-test record: ``n_hits`` half-sine pulses, exact modal response, sensor noise.

    Parameters
    ----------
    model : ModalModel
    sample_rate_hz, duration_s : float
        Sampling (Hz) and record length (s).
    input_dof : int
        DOF hit by the hammer.
    output_dofs : sequence of int
        DOFs carrying a sensor.
    rng : numpy.random.Generator
        Source of the pulse amplitudes and the noise.
    n_hits : int
        Hits in the record, evenly spaced by ``hit_interval_s`` (default fills the record).
    first_hit_s, pulse_duration_s : float
        Start of the first pulse and pulse length (s); a shorter pulse excites a wider band.
    amplitude_n, amplitude_spread : float
        Peak force drawn uniformly from ``amplitude_n * (1 +- amplitude_spread)`` (N).
    double_hit : (hit_index, delay_s, relative_amplitude), optional
        Adds a bounce after hit ``hit_index``: a second pulse ``delay_s`` after its start, with
        ``relative_amplitude`` times its peak.
    noise_percent : float
        Standard deviation of additive white Gaussian noise on each channel, in percent of that
        channel's noise-free RMS over the record.
    kind : {'displacement', 'velocity', 'acceleration'}
    clip_levels : dict, optional
        Channel name -> full-scale level: the channel is clipped to ``+-level`` after the noise
        (an overloaded amplifier).

    Returns
    -------
    HammerRecord
    """
    _check_record_options(sample_rate_hz=sample_rate_hz, duration_s=duration_s, n_hits=n_hits,
                          amplitude_spread=amplitude_spread, noise_percent=noise_percent)
    pulses = _pulses(duration_s=duration_s, n_hits=n_hits, first_hit_s=first_hit_s, hit_interval_s=hit_interval_s,
                     amplitude_n=amplitude_n, amplitude_spread=amplitude_spread, double_hit=double_hit, rng=rng)
    names = tuple(response_names) if response_names is not None else tuple(f"acc{d}" for d in output_dofs)
    if len(names) != len(output_dofs):
        raise SynthesisError(f"{len(names)} response names for {len(output_dofs)} output DOFs")
    channels = _hammer_channels(model, pulses, n_t=int(round(duration_s * sample_rate_hz)), sample_rate_hz=sample_rate_hz,
                                pulse_duration_s=pulse_duration_s, input_dof=input_dof, output_dofs=output_dofs, kind=kind,
                                noise_percent=noise_percent, rng=rng)
    _clip(channels, (force_name,) + names, clip_levels or {})
    order = np.argsort([p[0] for p in pulses])
    return HammerRecord(
        sample_rate_hz=float(sample_rate_hz),
        force_n=channels[0],
        responses=channels[1:],
        hit_times_s=np.array([pulses[i][0] for i in order]),
        hit_amplitudes_n=np.array([pulses[i][1] for i in order]),
        force_name=force_name,
        response_names=names,
    )


def _clip(channels: np.ndarray, names: tuple[str, ...], levels: dict[str, float]) -> None:
    """Each named channel clipped in place to ``+-level`` (an overloaded amplifier)."""
    for name, level in levels.items():
        if name not in names:
            raise SynthesisError(f"clip level for unknown channel {name!r}; channels are {names}")
        k = names.index(name)
        channels[k] = np.clip(channels[k], -level, level)


def _check_record_options(*, sample_rate_hz: float, duration_s: float, n_hits: int, amplitude_spread: float,
                          noise_percent: float) -> None:
    """:func:`synthesize_hammer_record`'s options checked, with messages that name the values."""
    if sample_rate_hz <= 0 or duration_s <= 0:
        raise SynthesisError(f"sample rate and duration must be > 0, got {sample_rate_hz} Hz, {duration_s} s")
    if n_hits < 1:
        raise SynthesisError(f"n_hits must be >= 1, got {n_hits}")
    if not 0 <= amplitude_spread < 1:
        raise SynthesisError(f"amplitude_spread must be in [0, 1), got {amplitude_spread}")
    if noise_percent < 0:
        raise SynthesisError(f"noise_percent must be >= 0, got {noise_percent}")


def _pulses(*, duration_s: float, n_hits: int, first_hit_s: float, hit_interval_s: float | None, amplitude_n: float,
            amplitude_spread: float, double_hit: tuple[int, float, float] | None,
            rng: np.random.Generator) -> list[tuple[float, float]]:
    """``(start s, peak N)`` of each half-sine pulse: the hits evenly spaced, their peaks drawn
    from ``amplitude_n * (1 +- amplitude_spread)``, and a bounce after one hit if asked."""
    interval = (duration_s - first_hit_s) / n_hits if hit_interval_s is None else hit_interval_s
    starts = first_hit_s + interval * np.arange(n_hits)
    if starts[-1] >= duration_s:
        raise SynthesisError(f"hit {n_hits} at {starts[-1]} s starts after the record ends ({duration_s} s)")
    amplitudes = amplitude_n * rng.uniform(1 - amplitude_spread, 1 + amplitude_spread, n_hits)
    pulses = list(zip(starts, amplitudes))
    if double_hit is not None:
        hit_index, delay_s, relative = double_hit
        if not 0 <= hit_index < n_hits:
            raise SynthesisError(f"double_hit index {hit_index} outside 0..{n_hits - 1}")
        pulses.append((starts[hit_index] + delay_s, amplitudes[hit_index] * relative))
    return pulses


def _hammer_channels(model: ModalModel, pulses: list[tuple[float, float]], *, n_t: int, sample_rate_hz: float,
                     pulse_duration_s: float, input_dof: int, output_dofs: Sequence[int], kind: str, noise_percent: float,
                     rng: np.random.Generator) -> np.ndarray:
    """The force (row 0) and the exact modal responses to the pulses (eq. 17-18), each with white
    Gaussian noise of ``noise_percent`` of its noise-free RMS; shape ``(1 + n_outputs, n_t)``."""
    t = np.arange(n_t) / sample_rate_hz
    force = np.zeros(n_t)
    responses = np.zeros((len(output_dofs), n_t))
    for start, amp in pulses:
        inside = (t >= start) & (t <= start + pulse_duration_s)
        force[inside] += amp * np.sin(np.pi * (t[inside] - start) / pulse_duration_s)
        responses += half_sine_response(
            model, t, start_s=start, duration_s=pulse_duration_s, amplitude_n=amp,
            input_dof=input_dof, outputs=list(output_dofs), kind=kind,
        )
    channels = np.vstack([force[np.newaxis, :], responses])
    rms = np.sqrt(np.mean(channels**2, axis=1, keepdims=True))
    return channels + rng.standard_normal(channels.shape) * rms * (noise_percent / 100.0)
