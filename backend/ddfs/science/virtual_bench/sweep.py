"""Sweep-sine runs: motor force commands through the exact linear model to the bench's sensors."""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.signal

from ..errors import InvalidInput
from ..measurement import Measurement
from ..rig import RigParameters
from .linear import ModalSimulator
from .record import BenchRecord, add_noise, modal_truth, quantise
from .sensors import GRATING_RESOLUTION_M, accelerometer_channels, encoder_resolution, scale_vector

__all__ = ["sweep_sine_run", "EXCITATIONS"]

EXCITATIONS = ("y1", "y2", "mimo")
_TAPER_FRACTION = 0.05  # Tukey taper at both ends: the chirp starts and stops without a step


def _log_chirp(t: np.ndarray, f0: float, f1: float) -> np.ndarray:
    x = scipy.signal.chirp(t, f0=f0, t1=t[-1], f1=f1, method="logarithmic", phi=-90.0)
    return x * scipy.signal.windows.tukey(t.size, _TAPER_FRACTION)


def _band_noise(n: int, fs: float, f0: float, f1: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise with a flat spectrum over [f0, f1] Hz (zero elsewhere), unit RMS."""
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1.0 / fs)
    spec[(f < f0) | (f > f1)] = 0.0
    x = np.fft.irfft(spec, n)
    x *= scipy.signal.windows.tukey(n, _TAPER_FRACTION)
    return x / np.sqrt(np.mean(x**2))


def sweep_sine_run(params: RigParameters, rng: np.random.Generator, *, excitation: str = "y1",
                   Z_g: float | None = None, X_g: float | None = None,
                   sample_rate_hz: float = 10_000.0, duration_s: float = 20.0,
                   f_start_hz: float = 10.0, f_stop_hz: float = 500.0, force_amplitude_n: float = 50.0,
                   noise_percent: float = 1.0, input_noise_percent: float = 0.5,
                   accelerometer_directions=("x", "y", "z"), name: str | None = None) -> BenchRecord:
    """One sweep-sine run of the rig (kind ``sweep_sine``).

    The drives are force (current) controlled and open loop, so the stage is free along y
    (the model's rigid-body mode): the tapered, zero-mean command keeps the drift small, and
    FRF estimation should detrend. Responses are simulated exactly through the 5-DOF model
    (:class:`~.linear.ModalSimulator`, first-order-hold discretisation), then sensor noise is
    added and the encoders and grating scales are quantised.

    Parameters
    ----------
    params : RigParameters
    rng : numpy.random.Generator
    excitation : {"y1", "y2", "mimo"}
        A logarithmic chirp on one motor's command, or uncorrelated band-limited random
        commands on both (for a MIMO FRF through the input cross-spectral matrix).
    Z_g, X_g : float, optional
        Centre-of-gravity configuration (m), default the rig's.
    sample_rate_hz, duration_s : float
        Sampling (Hz) and length (s).
    f_start_hz, f_stop_hz : float
        Swept band (Hz).
    force_amplitude_n : float
        Chirp amplitude, or RMS of the random commands (N at the nut).
    noise_percent, input_noise_percent : float
        Sensor noise (standard deviation, % of the channel's RMS) on responses and on the
        measured force/current.
    accelerometer_directions : sequence of {"x", "y", "z"}

    Returns
    -------
    BenchRecord
        Channels ``time``, ``force_y1``/``force_y2`` (N, from the current command; with
        ``current_y1``/``current_y2`` in A when the rig has motors and a lead), ``enc_y1``,
        ``enc_y2``, ``scale_y1``, ``scale_y2`` (m) and ``acc_c<k>_<d>`` (m/s^2).
        ``meta.inputs`` are the excited force channels, ``meta.outputs`` every response.
    """
    if excitation not in EXCITATIONS:
        raise InvalidInput(f"excitation must be one of {list(EXCITATIONS)}, got {excitation!r}")
    if not 0 < f_start_hz < f_stop_hz < sample_rate_hz / 2:
        raise InvalidInput(f"need 0 < f_start_hz ({f_start_hz!r}) < f_stop_hz ({f_stop_hz!r}) < sample_rate_hz / 2")
    if duration_s <= 0 or force_amplitude_n <= 0:
        raise InvalidInput(f"duration_s ({duration_s!r}) and force_amplitude_n ({force_amplitude_n!r}) must be > 0")
    rig = params.with_changes(Z_g=params.Z_g if Z_g is None else Z_g, X_g=params.X_g if X_g is None else X_g)
    sim = ModalSimulator.build(rig, sample_rate_hz)
    n = int(round(duration_s * sample_rate_hz))
    t = np.arange(n) / sample_rate_hz
    if excitation == "mimo":
        commands = {ax: force_amplitude_n * _band_noise(n, sample_rate_hz, f_start_hz, f_stop_hz, rng) for ax in ("y1", "y2")}
    else:
        commands = {excitation: force_amplitude_n * _log_chirp(t, f_start_hz, f_stop_hz)}

    acc = accelerometer_channels(accelerometer_directions)
    sensors = [("enc_y1", "y1", "displacement"), ("enc_y2", "y2", "displacement"),
               ("scale_y1", scale_vector(rig, "y1"), "displacement"), ("scale_y2", scale_vector(rig, "y2"), "displacement")]
    sensors += [(ch, loc, "acceleration") for ch, loc in acc.items()]
    clean = sim.simulate(commands, [(loc, q) for _, loc, q in sensors])

    arrays, units, enc_step = _measured_channels(rig, t, commands, sensors, clean, rng, noise_percent=noise_percent,
                                                 input_noise_percent=input_noise_percent)
    inputs = [f"force_{ax}" for ax in commands]
    outputs = [ch for ch, _, _ in sensors]
    meta = {"Z_g": rig.Z_g, "X_g": rig.X_g, "inputs": inputs, "outputs": outputs, "excitation": excitation,
            "signal": "random" if excitation == "mimo" else "log chirp", "f_start_hz": f_start_hz, "f_stop_hz": f_stop_hz,
            "response_dofs": {ch: loc for ch, loc in acc.items()},
            "sensors": {"encoder_resolution_m": enc_step, "grating_resolution_m": GRATING_RESOLUTION_M,
                        "noise_percent": noise_percent, "input_noise_percent": input_noise_percent}}
    truth = {"rig": rig.to_dict(), **modal_truth(rig), "simulation": "modal superposition, exact first-order-hold discretisation"}
    measurement = Measurement.from_arrays(arrays, units=units, sample_rate=sample_rate_hz, meta={"synthetic": True})
    stem = name or f"sweep_{excitation}_zg{rig.Z_g * 1e3:.0f}_xg{rig.X_g * 1e3:.0f}"
    return BenchRecord(name=stem, kind="sweep_sine", measurement=measurement, meta=meta, truth=truth)


def _measured_channels(rig: RigParameters, t: np.ndarray, commands: dict[str, np.ndarray], sensors: list[tuple[str, Any, str]],
                       clean: list[np.ndarray], rng: np.random.Generator, *, noise_percent: float,
                       input_noise_percent: float) -> tuple[dict[str, np.ndarray], dict[str, str], float]:
    """What the bench records: the force commands with input noise (and the motor currents they
    take, F = 2 pi k_t i / lead), each sensor's clean response with noise, the encoders and
    grating scales quantised; the channels, their units and the encoder step (m)."""
    arrays: dict[str, np.ndarray] = {"time": t}
    units = {"time": "s"}
    has_current = rig.motors is not None and rig.lead is not None
    for ax, force in commands.items():
        arrays[f"force_{ax}"] = add_noise(force, input_noise_percent, rng)
        units[f"force_{ax}"] = "N"
        if has_current:
            # ball screw: F = 2 pi T / lead, T = k_t i (ideal efficiency)
            gain = rig.lead / (2.0 * np.pi * rig.motors[ax].k_t)
            arrays[f"current_{ax}"] = arrays[f"force_{ax}"] * gain
            units[f"current_{ax}"] = "A"
    enc_step = encoder_resolution(rig)
    for (ch, _, q), y in zip(sensors, clean):
        noisy = add_noise(y, noise_percent, rng)
        if ch.startswith("enc_"):
            noisy = quantise(noisy, enc_step)
        elif ch.startswith("scale_"):
            noisy = quantise(noisy, GRATING_RESOLUTION_M)
        arrays[ch] = noisy
        units[ch] = "m" if q == "displacement" else "m/s^2"
    return arrays, units, enc_step
