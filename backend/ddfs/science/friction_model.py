"""Stribeck + Coulomb + viscous friction of one feed axis (paper eq. 20).

The paper writes the friction magnitude for ``v != 0`` as

    c_y(v) = F_C + (F_S - F_C) exp(-|v / v_s|^delta) + F_v v            (eq. 20)

and applies it with ``sign(ydot)`` in eq. 21 (``c_y sign(ydot)``). Multiplying the whole of eq. 20,
viscous term included, by ``sign(v)`` would give ``F_v |v|``, a viscous force that does not reverse
with the motion; eq. 20 is evidently written for ``v > 0``, where ``F_v v = F_v |v|``. The signed
friction force used here is therefore

    F(v) = sign(v) [F_C + (F_S - F_C) exp(-|v / v_s|^delta)] + F_v v,

which is odd in ``v`` and equals eq. 20 for ``v > 0``. ``F`` is the force the drive has to supply to
keep the axis sliding at velocity ``v`` (same sign as ``v``).

At ``v = 0`` the map returns 0 (``sign(0) = 0``): eq. 20 is not defined there, the static force of a
stuck axis is whatever the applied load is up to ``F_S``, and a simulation has to treat sticking
itself. Parameters are in SI: N, m/s, N s/m; ``delta`` is dimensionless.

This module is standalone (numpy only) so that the identification, the virtual test bench and
the simulation share one definition.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ddfs.science.errors import InvalidInput

__all__ = [
    "PARAMETER_NAMES",
    "StribeckParameters",
    "friction_force",
    "friction_force_jacobian",
    "friction_magnitude",
    "friction_magnitude_jacobian",
    "PARAMETER_UNITS",
]

#: Order of the parameters in every Jacobian column and parameter vector of this package.
PARAMETER_NAMES: tuple[str, ...] = ("F_C", "F_S", "v_s", "delta", "F_v")
#: SI unit of each parameter, as messages write it ("" for the dimensionless exponent).
PARAMETER_UNITS: dict[str, str] = {"F_C": "N", "F_S": "N", "v_s": "m/s", "delta": "", "F_v": "N s/m"}


@dataclass(frozen=True)
class StribeckParameters:
    """Parameters of eq. 20 for one axis and one direction of motion.

    Attributes
    ----------
    F_C : float
        Coulomb friction, N (>= 0).
    F_S : float
        Maximum static (breakaway) friction, N (>= 0). Usually ``F_S >= F_C``; a value below
        ``F_C`` is allowed (it is what some data say) and gives a friction that rises from rest.
    v_s : float
        Stribeck velocity, m/s (> 0). Table 1's 73.2533 mm/min is 1.22089e-3 m/s.
    delta : float
        Stribeck shape exponent, dimensionless (> 0); 2 (Gaussian) is the common default and the
        paper does not list its value.
    F_v : float
        Viscous coefficient, N s/m.
    """

    F_C: float
    F_S: float
    v_s: float
    delta: float = 2.0
    F_v: float = 0.0

    def __post_init__(self) -> None:
        for name in PARAMETER_NAMES:
            value = float(getattr(self, name))
            if not np.isfinite(value):
                raise InvalidInput(f"friction parameter {name} must be finite, got {value!r}")
            object.__setattr__(self, name, value)
        if self.F_C < 0.0:
            raise InvalidInput(f"Coulomb friction F_C must be >= 0 N, got {self.F_C!r}")
        if self.F_S < 0.0:
            raise InvalidInput(f"static friction F_S must be >= 0 N, got {self.F_S!r}")
        if self.v_s <= 0.0:
            raise InvalidInput(f"Stribeck velocity v_s must be > 0 m/s, got {self.v_s!r}")
        if self.delta <= 0.0:
            raise InvalidInput(f"Stribeck exponent delta must be > 0, got {self.delta!r}")

    def as_array(self) -> np.ndarray:
        """The parameters as a float64 vector in :data:`PARAMETER_NAMES` order, shape (5,)."""
        return np.array([getattr(self, name) for name in PARAMETER_NAMES], dtype=np.float64)

    @classmethod
    def from_array(cls, values: np.ndarray) -> "StribeckParameters":
        """Inverse of :meth:`as_array`."""
        values = np.asarray(values, dtype=np.float64)
        if values.shape != (len(PARAMETER_NAMES),):
            raise InvalidInput(f"expected {len(PARAMETER_NAMES)} parameters, got shape {values.shape}")
        return cls(**dict(zip(PARAMETER_NAMES, (float(v) for v in values))))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "StribeckParameters":
        """Build from a mapping with keys ``F_C, F_S, v_s, F_v`` and optional ``delta`` (default 2,
        since Table 1 of the paper gives none). Extra keys (``rmse``, ``stderr``...) are ignored."""
        missing = [name for name in ("F_C", "F_S", "v_s", "F_v") if name not in data]
        if missing:
            raise InvalidInput(f"friction parameters lack {missing}; got keys {sorted(data)}")
        delta = data.get("delta", 2.0)
        return cls(
            F_C=data["F_C"], F_S=data["F_S"], v_s=data["v_s"],
            delta=2.0 if delta is None else delta, F_v=data["F_v"],
        )

    def to_dict(self) -> dict[str, float]:
        """``{"F_C", "F_S", "v_s", "delta", "F_v"}`` as floats (SI)."""
        return {name: float(getattr(self, name)) for name in PARAMETER_NAMES}

    def force(self, velocity: np.ndarray) -> np.ndarray:
        """Signed friction force at ``velocity``; see :func:`friction_force`."""
        return friction_force(velocity, self)


def _as_velocity(velocity: Any) -> np.ndarray:
    v = np.asarray(velocity, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise InvalidInput("velocity contains NaN or infinite values")
    return v


def friction_magnitude(speed: Any, params: StribeckParameters) -> np.ndarray:
    """Friction magnitude ``g(u) = F_C + (F_S - F_C) exp(-(u / v_s)^delta) + F_v u`` for speed
    ``u = |v| >= 0`` (eq. 20 for ``v > 0``).

    Parameters
    ----------
    speed : array_like, m/s
        Non-negative speeds, any shape.
    params : StribeckParameters

    Returns
    -------
    numpy.ndarray, N, same shape as ``speed``.
    """
    u = _as_velocity(speed)
    if np.any(u < 0.0):
        raise InvalidInput("speed must be >= 0; pass signed velocities to friction_force")
    stribeck = np.exp(-((u / params.v_s) ** params.delta))
    return params.F_C + (params.F_S - params.F_C) * stribeck + params.F_v * u


def friction_magnitude_jacobian(speed: Any, params: StribeckParameters) -> np.ndarray:
    """Analytic derivatives of :func:`friction_magnitude` with respect to
    ``(F_C, F_S, v_s, delta, F_v)``.

    With ``x = u / v_s`` and ``E = exp(-x^delta)``:

    - dg/dF_C = 1 - E,  dg/dF_S = E,
    - dg/dv_s = (F_S - F_C) E delta x^delta / v_s,
    - dg/ddelta = -(F_S - F_C) E x^delta ln x   (0 at u = 0, the limit),
    - dg/dF_v = u.

    Returns
    -------
    numpy.ndarray, shape ``speed.shape + (5,)``.
    """
    u = _as_velocity(speed)
    if np.any(u < 0.0):
        raise InvalidInput("speed must be >= 0; pass signed velocities to friction_force_jacobian")
    x = u / params.v_s
    x_delta = x**params.delta
    stribeck = np.exp(-x_delta)
    dip = params.F_S - params.F_C
    with np.errstate(divide="ignore", invalid="ignore"):
        log_x = np.where(x > 0.0, np.log(np.where(x > 0.0, x, 1.0)), 0.0)
    jac = np.empty(u.shape + (len(PARAMETER_NAMES),), dtype=np.float64)
    jac[..., 0] = 1.0 - stribeck
    jac[..., 1] = stribeck
    jac[..., 2] = dip * stribeck * params.delta * x_delta / params.v_s
    jac[..., 3] = -dip * stribeck * x_delta * log_x
    jac[..., 4] = u
    return jac


def friction_force(velocity: Any, params: StribeckParameters) -> np.ndarray:
    """Signed friction force of eq. 20, ``sign(v) g(|v|)`` (module docstring for the reading).

    Parameters
    ----------
    velocity : array_like, m/s
        Any shape.
    params : StribeckParameters

    Returns
    -------
    numpy.ndarray, N, same shape as ``velocity``; 0 where ``v == 0``.
    """
    v = _as_velocity(velocity)
    return np.sign(v) * friction_magnitude(np.abs(v), params)


def friction_force_jacobian(velocity: Any, params: StribeckParameters) -> np.ndarray:
    """Derivatives of :func:`friction_force` wrt ``(F_C, F_S, v_s, delta, F_v)``.

    Returns
    -------
    numpy.ndarray, shape ``velocity.shape + (5,)``; the ``F_v`` column is ``v`` itself.
    """
    v = _as_velocity(velocity)
    return np.sign(v)[..., None] * friction_magnitude_jacobian(np.abs(v), params)
