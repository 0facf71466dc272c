"""Model frequency response functions from the modal solution.

For real (classically damped) modes with mass-normalised shapes phi_r,

    H_oi(omega) = sum_r (b_o . phi_r)(b_i . phi_r) / (omega_r^2 - omega^2 + j omega c_r),

with c_r = 2 zeta_r omega_r (modal damping) or c_r = alpha + beta omega_r^2 (Rayleigh,
C = alpha M + beta K, which is diagonalised by the same modes, so the sum is exact).
b_i and b_o map q to the displacement at the input and output locations
(:func:`~ddfs.science.dynamics.kinematics.location_vector`), hence H_oi = H_io.
Mobility is j omega H, accelerance -omega^2 H.

Default damping, when the rig has none: 2 % modal damping on every elastic mode
(:data:`DEFAULT_DAMPING_RATIO`), a typical value for ball-screw feed drives; the rigid-body
mode stays undamped.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from ..errors import InvalidInput
from ..rig import RigParameters
from .kinematics import location_vector
from .modal import modes as _modes

__all__ = ["DEFAULT_DAMPING_RATIO", "QUANTITIES", "frf", "modal_damping_coefficients"]

DEFAULT_DAMPING_RATIO = 0.02
QUANTITIES = ("receptance", "mobility", "accelerance")


def modal_damping_coefficients(params: RigParameters, omega_r: np.ndarray) -> np.ndarray:
    """Modal damping coefficients c_r (1/s) for natural frequencies ``omega_r`` (rad/s, ascending).

    Rigid-body modes (omega_r = 0) get c_r = 0 with modal ratios (there is no ratio of a zero
    frequency) and c_r = alpha with Rayleigh damping (mass-proportional damping to ground).
    """
    omega_r = np.asarray(omega_r, dtype=float)
    damping = params.damping
    elastic = omega_r > 0
    c = np.zeros_like(omega_r)
    if damping is None or damping.model == "modal":
        zeta = (np.full(int(elastic.sum()), DEFAULT_DAMPING_RATIO) if damping is None
                else damping.ratios_for(int(elastic.sum())))
        c[elastic] = 2.0 * zeta * omega_r[elastic]
    else:
        c = damping.alpha + damping.beta * omega_r**2
    return c


def frf(params: RigParameters, *, input: str, output: str, frequency_hz,
        quantity: str = "receptance", model: str = "paper",
        corners: Mapping[str, Sequence[float]] | None = None,
        Z_g: float | None = None, X_g: float | None = None) -> np.ndarray:
    """Model FRF from a unit force at ``input`` to the motion at ``output``.

    Parameters
    ----------
    params : RigParameters
        Damping from ``params.damping`` (modal ratios or Rayleigh), else 2 % modal.
    input : str
        ``"y1"`` or ``"y2"`` (force on nut i along y), a corner ``"c1"`` ... ``"c4"`` (force
        along y) or ``"c1.z"`` (force along a direction), or any DOF (a moment for angles).
    output : str
        A DOF (``"y"``, ``"theta_gz"`` ...) or a corner and direction (``"c3.z"``).
    frequency_hz : array_like
        Shape (n_f,), Hz, >= 0.
    quantity : {"receptance", "mobility", "accelerance"}
        m/N, (m/s)/N or (m/s^2)/N (rad for angular outputs).
    model : {"paper", "two_dof"}
    corners : mapping, optional
        Corner coordinates, see :mod:`~ddfs.science.dynamics.kinematics`.
    Z_g, X_g : float, optional
        Override the rig's centre-of-gravity position (m).

    Returns
    -------
    numpy.ndarray
        Complex, shape (n_f,).

    Raises
    ------
    ValueError
        Unknown location or quantity, negative frequencies, or a receptance/mobility at 0 Hz
        of a model with an undamped rigid-body mode (unbounded there).
    """
    if quantity not in QUANTITIES:
        raise InvalidInput(f"quantity must be one of {list(QUANTITIES)}, got {quantity!r}")
    f = np.asarray(frequency_hz, dtype=float)
    if f.ndim != 1 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise InvalidInput(f"frequency_hz must be a 1-D array of finite values >= 0 Hz, got shape {f.shape}")
    res = _modes(params, model=model, Z_g=Z_g, X_g=X_g)
    cfg = res.configuration
    b_in = location_vector(params, input, model=model, corners=corners, X_g=cfg["X_g"], Z_g=cfg["Z_g"])
    b_out = location_vector(params, output, model=model, corners=corners, X_g=cfg["X_g"], Z_g=cfg["Z_g"])
    omega_r = 2.0 * np.pi * res.frequencies_hz
    omega_r[[m.name == "axial" and m.frequency_hz == 0.0 for m in res.modes]] = 0.0
    c = modal_damping_coefficients(params, omega_r)
    participation = (b_out @ res.shapes) * (b_in @ res.shapes)  # (n_modes,)
    w = 2.0 * np.pi * f[:, None]
    den = omega_r[None, :] ** 2 - w**2 + 1j * w * c[None, :]
    singular = (den == 0)
    if quantity != "accelerance" and np.any(singular & (participation[None, :] != 0)):
        raise InvalidInput(
            f"{quantity} is unbounded at 0 Hz: the {model} model has an undamped rigid-body mode; "
            "start frequency_hz above 0 or use accelerance")
    with np.errstate(divide="ignore", invalid="ignore"):
        H = np.where(singular, 0.0, participation[None, :] / np.where(singular, 1.0, den))
    if quantity == "receptance":
        return H.sum(axis=1)
    if quantity == "mobility":
        return (1j * w * H).sum(axis=1)
    # accelerance: -omega^2 / (omega_r^2 - omega^2 + j omega c) -> 1 as omega -> 0 for an
    # undamped rigid mode (the mass line), so use that limit at 0 Hz
    A = -(w**2) * H
    A = np.where(singular, participation[None, :], A)
    return A.sum(axis=1)
