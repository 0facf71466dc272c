"""Exact time-domain simulation of the linear 5-DOF model (eq. 13-16) by modal superposition.

With the mass-normalised shapes phi_r of :func:`ddfs.science.dynamics.modes` and the modal
damping coefficients c_r of :func:`ddfs.science.dynamics.frf.modal_damping_coefficients`
(the rig's modal ratios or Rayleigh coefficients, else 2 %), each modal coordinate obeys

    eta_r'' + c_r eta_r' + omega_r^2 eta_r = phi_r^T B_in F(t),

and any sensor reads ``b_out . q = sum_r (b_out . phi_r) eta_r``. Each mode's 2-state system is
discretised *exactly* for a force that is piecewise linear between samples (first-order hold,
``scipy.signal.cont2discrete(method="foh")``) and run with ``scipy.signal.lfilter``. The rigid
body mode (omega_r = 0, the stage moving freely along y) is the exact double integrator.

Why first-order hold: a sampled force record carries no information about the force between
samples; the piecewise-linear reading is the one whose sampled-data transfer function matches
the continuous model FRF to O((omega T)^2) (a zero-order hold would add a half-sample delay,
about 6 degrees of phase at 350 Hz and 10 kHz, which an FRF estimator would report as a model
error). The closed-loop servo runs (:mod:`.servo`) hold their force over the sample, so they
use a zero-order hold of the whole state-space model instead (that *is* what a DAC does).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.signal

from ..dynamics import location_vector, modes
from ..dynamics.frf import modal_damping_coefficients
from ..errors import InvalidInput
from ..rig import RigParameters

__all__ = ["ModalSimulator", "QUANTITY_ROWS"]

#: Output row of a mode's discrete system for each measured quantity.
QUANTITY_ROWS = {"displacement": 0, "velocity": 1, "acceleration": 2}


@dataclass(frozen=True)
class ModalSimulator:
    """The rig at one (Z_g, X_g) configuration, ready to simulate sampled records.

    Attributes
    ----------
    params : RigParameters
        The rig, with ``Z_g``/``X_g`` set to the simulated configuration.
    sample_rate_hz : float
    omega_r : numpy.ndarray
        Shape (n,), natural frequencies in rad/s (0 for the rigid-body mode).
    c_r : numpy.ndarray
        Shape (n,), modal damping coefficients in 1/s (c_r = 2 zeta_r omega_r).
    shapes : numpy.ndarray
        Shape (5, n), mass-normalised mode shapes (columns).
    """

    params: RigParameters
    sample_rate_hz: float
    omega_r: np.ndarray
    c_r: np.ndarray
    shapes: np.ndarray

    @classmethod
    def build(cls, params: RigParameters, sample_rate_hz: float) -> "ModalSimulator":
        """Modes of ``params`` at its own ``Z_g``/``X_g`` (use ``params.with_changes`` to move them)."""
        if not (np.isfinite(sample_rate_hz) and sample_rate_hz > 0):
            raise InvalidInput(f"sample_rate_hz must be > 0, got {sample_rate_hz!r}")
        res = modes(params)
        omega = 2.0 * np.pi * np.asarray(res.frequencies_hz, dtype=float)
        omega[0] = 0.0 if res.frequencies_hz[0] == 0.0 else omega[0]
        nyquist = np.pi * sample_rate_hz
        if omega.max() >= nyquist:
            raise InvalidInput(f"sample_rate_hz {sample_rate_hz!r} is below twice the highest natural frequency "
                             f"({omega.max() / 2 / np.pi:.1f} Hz)")
        return cls(params=params, sample_rate_hz=float(sample_rate_hz), omega_r=omega,
                   c_r=modal_damping_coefficients(params, omega), shapes=np.asarray(res.shapes, dtype=float))

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega_r / (2.0 * np.pi)

    @property
    def damping_ratios(self) -> np.ndarray:
        """zeta_r = c_r / (2 omega_r); 0 for the rigid-body mode."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.omega_r > 0, self.c_r / (2.0 * np.where(self.omega_r > 0, self.omega_r, 1.0)), 0.0)

    def location(self, location: str | np.ndarray) -> np.ndarray:
        """Row vector b (shape (5,)) of a location name (``"y1"``, ``"c1.z"``) or b itself."""
        if isinstance(location, str):
            p = self.params
            return location_vector(p, location, X_g=p.X_g, Z_g=p.Z_g)
        b = np.asarray(location, dtype=float)
        if b.shape != (self.shapes.shape[0],):
            raise InvalidInput(f"a location vector must have shape ({self.shapes.shape[0]},), got {b.shape}")
        return b

    def _mode_filters(self, r: int) -> tuple[np.ndarray, np.ndarray]:
        """Numerators (3, k) for displacement/velocity/acceleration and the denominator of mode r."""
        w2, c = self.omega_r[r] ** 2, self.c_r[r]
        A = np.array([[0.0, 1.0], [-w2, -c]])
        B = np.array([[0.0], [1.0]])
        C = np.array([[1.0, 0.0], [0.0, 1.0], [-w2, -c]])
        D = np.array([[0.0], [0.0], [1.0]])
        Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C, D), 1.0 / self.sample_rate_hz, method="foh")
        num, den = scipy.signal.ss2tf(Ad, Bd, Cd, Dd)
        return np.atleast_2d(num), den

    def simulate(self, forces: dict[str | tuple, np.ndarray], outputs: Sequence[tuple[str | np.ndarray, str]]) -> np.ndarray:
        """Response of the sensors to forces, sampled at ``sample_rate_hz``, from rest.

        Parameters
        ----------
        forces : dict
            Input location (``"y1"``: force on nut 1 along y; ``"c1.z"``: a force at a corner;
            or a location vector as a tuple) -> force samples in N, all of shape (n_t,).
        outputs : sequence of (location, quantity)
            Sensors: location as in :meth:`location`, quantity ``"displacement"`` (m),
            ``"velocity"`` (m/s) or ``"acceleration"`` (m/s^2); rad for angular DOFs.

        Returns
        -------
        numpy.ndarray
            Shape (n_out, n_t).
        """
        if not forces:
            raise InvalidInput("forces must name at least one input location")
        arrays = [np.asarray(f, dtype=float) for f in forces.values()]
        n_t = arrays[0].shape[0]
        if any(a.shape != (n_t,) for a in arrays):
            raise InvalidInput(f"every force must be 1-D of one length, got {[a.shape for a in arrays]}")
        b_in = np.array([self.location(np.asarray(k) if isinstance(k, tuple) else k) for k in forces])
        modal_force = (b_in @ self.shapes).T @ np.vstack(arrays)  # (n_modes, n_t)
        rows = []
        for loc, quantity in outputs:
            if quantity not in QUANTITY_ROWS:
                raise InvalidInput(f"quantity must be one of {list(QUANTITY_ROWS)}, got {quantity!r}")
            rows.append((self.location(loc) @ self.shapes, QUANTITY_ROWS[quantity]))
        out = np.zeros((len(rows), n_t))
        for r in range(self.shapes.shape[1]):
            num, den = self._mode_filters(r)
            needed = sorted({q for _, q in rows})
            responses = {q: scipy.signal.lfilter(num[q], den, modal_force[r]) for q in needed}
            for k, (participation, q) in enumerate(rows):
                out[k] += participation[r] * responses[q]
        return out

    def sampled_frf(self, frequency_hz: np.ndarray, *, input: str, output: str, quantity: str = "receptance") -> np.ndarray:
        """Transfer function of the discretised simulator at z = exp(j omega T), complex (n_f,).

        Lets a test separate discretisation error from the simulation itself.
        """
        q = {"receptance": 0, "mobility": 1, "accelerance": 2}[quantity]
        z = np.exp(2j * np.pi * np.asarray(frequency_hz, dtype=float) / self.sample_rate_hz)
        participation = (self.location(output) @ self.shapes) * (self.location(input) @ self.shapes)
        H = np.zeros(z.shape, dtype=complex)
        for r in range(self.shapes.shape[1]):
            num, den = self._mode_filters(r)
            H += participation[r] * np.polyval(num[q], z) / np.polyval(den, z)
        return H
