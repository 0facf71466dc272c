"""What every virtual-bench generator returns: a measurement, its dataset kind, metadata and truth."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidInput
from ..jsonable import jsonable

from ..dynamics import modes
from ..dynamics.frf import modal_damping_coefficients
from ..measurement import Measurement
from ..rig import RigParameters

__all__ = ["BenchRecord", "modal_truth", "add_noise", "quantise", "jsonable"]


@dataclass(frozen=True)
class BenchRecord:
    """One virtual-bench file before it is written.

    Attributes
    ----------
    name : str
        File stem, unique within a campaign (``"sweep_y1_zg150_xg200"``).
    kind : str
        Dataset kind of :data:`ddfs.ingest.KINDS` (``"sweep_sine"``, ``"hammer"`` ...).
    measurement : Measurement
        The channels as the bench's data acquisition would record them (SI units).
    meta : dict
        Dataset metadata for the upload: ``Z_g``/``X_g`` (m), ``inputs``/``outputs``,
        ``response_dofs``, ``controller``, ``sensors`` ... (JSON-serialisable).
    truth : dict
        What generated the data: rig parameters, modal frequencies and damping at the record's
        configuration, friction coefficients, masses, hit times ... (JSON-serialisable).
    """

    name: str
    kind: str
    measurement: Measurement
    meta: dict[str, Any] = field(default_factory=dict)
    truth: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Everything but the samples: name, kind, channels (name, unit, length), meta, truth."""
        return {
            "name": self.name, "kind": self.kind,
            "channels": [{"name": c.name, "unit": c.unit, "length": c.length} for c in self.measurement.channels],
            "sample_rate": self.measurement.sample_rate,
            "meta": jsonable(self.meta), "truth": jsonable(self.truth),
        }


def modal_truth(params: RigParameters) -> dict[str, Any]:
    """Modal truth of ``params`` at its own Z_g/X_g: frequencies (Hz), damping ratios, names, shapes.

    Damping is what the simulation used: the rig's modal ratios or Rayleigh coefficients
    (zeta_r = c_r / (2 omega_r)), else the 2 % default of :mod:`ddfs.science.dynamics.frf`.
    """
    res = modes(params)
    omega = 2.0 * np.pi * res.frequencies_hz
    omega[0] = 0.0 if res.frequencies_hz[0] == 0.0 else omega[0]
    c = modal_damping_coefficients(params, omega)
    out = []
    for r, mode in enumerate(res.modes):
        zeta = float(c[r] / (2.0 * omega[r])) if omega[r] > 0 else 0.0
        out.append({"index": r, "frequency_hz": float(mode.frequency_hz), "damping_ratio": zeta, "name": mode.name,
                    "shape": dict(mode.shape)})
    return {"Z_g": params.Z_g, "X_g": params.X_g, "modes": out}


def add_noise(values: np.ndarray, percent: float, rng: np.random.Generator) -> np.ndarray:
    """Additive white Gaussian noise with a standard deviation of ``percent`` of the RMS of ``values``."""
    if percent < 0:
        raise InvalidInput(f"noise percent must be >= 0, got {percent!r}")
    values = np.asarray(values, dtype=float)
    rms = float(np.sqrt(np.mean(values**2))) if values.size else 0.0
    return values + rng.standard_normal(values.shape) * rms * percent / 100.0


def quantise(values: np.ndarray, step: float) -> np.ndarray:
    """Round to the sensor's resolution ``step`` (e.g. 1e-7 m for a 0.1 um grating scale)."""
    if not step > 0:
        raise InvalidInput(f"quantisation step must be > 0, got {step!r}")
    return np.round(np.asarray(values, dtype=float) / step) * step
