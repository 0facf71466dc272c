"""Error sources a real bench has and the 5-DOF model lacks, as options of a closed-loop run.

Every source has physical units and a default of zero, so that a run without them is the model
as the paper writes it (docs/paper-notes.md, section 17, gives the plausible ranges):

- **lead error per screw** (:class:`LeadError`, ISO 3408-3's travel deviation): the nut's free
  position is the encoder's nominal position plus e(p) = c p + A sin(2 pi p / lambda + phase),
  a cumulative part c (um/m) and a periodic one of amplitude A (um) and wavelength lambda (one
  screw revolution, the lead, by default). The nut DOF y_i of the model is where the nut is; the
  motor encoder reads its rotor angle times the *nominal* lead, y_i - e(y_i). A kinematic error,
  invisible to a loop closed on the encoders, seen by the grating scales.
- **feedback** (:data:`FEEDBACK`): the position loop closed on the grating scales (the design of
  :mod:`.controllers`) or on the motor encoders ("the feedback loop is realized by the encoder",
  section 4.1.2): with ``"encoders"`` every controller reads the encoder where it reads a scale.
  The errors are always measured on the true scale positions.
- **guideway pitch** theta_gx^0(y) (:class:`GuidewayPitch`, eq. 33: theta_gx = theta_gx^0 +
  Delta theta_gx): the rails' own angular error along the travel, an offset (the assembly angle),
  a slope and a periodic part, in urad. It is geometry: the stage tilts with the rail and the
  interferometer sees theta_gx^0(y) + theta_gx, where the model's theta_gx is the dynamic part.
- **design model off from the plant** (``design_friction``, ``design_stiffness``): the
  controller's design rig has each axis's friction (F_C, F_S, F_v) and the stiffnesses (k_e1, k_e2,
  k_bx, k_bz) off by these fractions. Only model-based controllers see it (CCSMC's eq. 26 uses the
  model's F and K; the P-PI loops only its masses).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InvalidInput
from ..rig import AXES, RigParameters

__all__ = ["FEEDBACK", "LeadError", "GuidewayPitch", "ErrorSources", "NO_ERRORS"]

#: Where the controllers' position feedback comes from, the first the default.
FEEDBACK = ("scales", "encoders")

_UM, _URAD = 1e-6, 1e-6


def _finite(name: str, value: float) -> float:
    v = float(value)
    if not np.isfinite(v):
        raise InvalidInput(f"{name} must be finite, got {value!r}")
    return v


@dataclass(frozen=True)
class LeadError:
    """Travel deviation of one screw: e(p) = c p + A sin(2 pi p / lambda + phase), p the nut's
    position along the travel (m, 0 at the start of the reference).

    Attributes
    ----------
    cumulative_um_per_m : float
        c, um of deviation per m of travel (ISO 3408-3's mean travel deviation; also a screw warmer
        than its pair by 1 K: about 12 um/m for steel).
    periodic_um : float
        A, amplitude of the periodic deviation, um (half the variation within one revolution, v_2pi).
    wavelength_m : float or None
        lambda, m; None: the screw's lead (one revolution).
    phase_rad : float
    """

    cumulative_um_per_m: float = 0.0
    periodic_um: float = 0.0
    wavelength_m: float | None = None
    phase_rad: float = 0.0

    def __post_init__(self):
        for name in ("cumulative_um_per_m", "periodic_um", "phase_rad"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if self.wavelength_m is not None and not (np.isfinite(self.wavelength_m) and self.wavelength_m > 0):
            raise InvalidInput(f"wavelength_m must be > 0 m, got {self.wavelength_m!r}")

    @property
    def active(self) -> bool:
        return self.cumulative_um_per_m != 0.0 or self.periodic_um != 0.0

    def lane(self, lead: float) -> np.ndarray:
        """(offset, slope, amplitude, wavenumber, phase) of e(p) in SI (m, 1, m, rad/m, rad)."""
        wavelength = lead if self.wavelength_m is None else self.wavelength_m
        return np.array([0.0, self.cumulative_um_per_m * _UM, self.periodic_um * _UM, 2.0 * np.pi / wavelength,
                         self.phase_rad])

    def at(self, p, lead: float) -> np.ndarray:
        """e(p), m."""
        _, c, A, k, phase = self.lane(lead)
        p = np.asarray(p, dtype=float)
        return c * p + A * np.sin(k * p + phase)


@dataclass(frozen=True)
class GuidewayPitch:
    """The rails' angular error about x along the travel, theta_gx^0(y) = offset + slope y +
    A sin(2 pi y / lambda + phase) (eq. 33), y the stage position (m, 0 at the start).

    Attributes
    ----------
    offset_urad, slope_urad_per_m, periodic_urad : float
        urad, urad/m, urad.
    wavelength_m : float
        m (a rail's waviness: the block spacing to a rail segment).
    phase_rad : float
    """

    offset_urad: float = 0.0
    slope_urad_per_m: float = 0.0
    periodic_urad: float = 0.0
    wavelength_m: float = 0.1
    phase_rad: float = 0.0

    def __post_init__(self):
        for name in ("offset_urad", "slope_urad_per_m", "periodic_urad", "phase_rad"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if not (np.isfinite(self.wavelength_m) and self.wavelength_m > 0):
            raise InvalidInput(f"wavelength_m must be > 0 m, got {self.wavelength_m!r}")

    @property
    def active(self) -> bool:
        return self.offset_urad != 0.0 or self.slope_urad_per_m != 0.0 or self.periodic_urad != 0.0

    def lane(self) -> np.ndarray:
        """(offset, slope, amplitude, wavenumber, phase) of theta_gx^0(y) in SI (rad, rad/m, rad, rad/m, rad)."""
        return np.array([self.offset_urad * _URAD, self.slope_urad_per_m * _URAD, self.periodic_urad * _URAD,
                         2.0 * np.pi / self.wavelength_m, self.phase_rad])

    def at(self, y) -> np.ndarray:
        """theta_gx^0(y), rad."""
        a, c, A, k, phase = self.lane()
        y = np.asarray(y, dtype=float)
        return a + c * y + A * np.sin(k * y + phase)


@dataclass(frozen=True)
class ErrorSources:
    """The error sources of one run (module docstring); all zero by default.

    Attributes
    ----------
    lead : tuple of LeadError
        Screw y1's, screw y2's.
    feedback : str
        One of :data:`FEEDBACK`.
    guideway_pitch : GuidewayPitch
    design_friction : tuple of float
        Per axis (y1, y2), the fraction by which the design model's friction (F_C, F_S, F_v) is
        off from the plant's (+0.3: 30 % too high).
    design_stiffness : float
        The fraction by which the design model's k_e1, k_e2, k_bx and k_bz are off.
    """

    lead: tuple[LeadError, LeadError] = field(default_factory=lambda: (LeadError(), LeadError()))
    feedback: str = "scales"
    guideway_pitch: GuidewayPitch = field(default_factory=GuidewayPitch)
    design_friction: tuple[float, float] = (0.0, 0.0)
    design_stiffness: float = 0.0

    def __post_init__(self):
        if len(self.lead) != 2 or not all(isinstance(e, LeadError) for e in self.lead):
            raise InvalidInput("lead must be two LeadError, one per screw (y1, y2)")
        object.__setattr__(self, "lead", tuple(self.lead))
        if self.feedback not in FEEDBACK:
            raise InvalidInput(f"feedback must be one of {list(FEEDBACK)}, got {self.feedback!r}")
        if len(self.design_friction) != 2:
            raise InvalidInput(f"design_friction must be two fractions (y1, y2), got {self.design_friction!r}")
        fr = tuple(_finite("design_friction", f) for f in self.design_friction)
        if min(fr) <= -1.0:
            raise InvalidInput(f"design_friction must be > -1 (a friction of the same sign), got {fr}")
        object.__setattr__(self, "design_friction", fr)
        k = _finite("design_stiffness", self.design_stiffness)
        if k <= -1.0:
            raise InvalidInput(f"design_stiffness must be > -1 (a positive stiffness), got {k}")
        object.__setattr__(self, "design_stiffness", k)

    @property
    def sensor_errors_active(self) -> bool:
        return any(e.active for e in self.lead) or self.guideway_pitch.active

    def sensor_lanes(self, lead: float) -> np.ndarray:
        """Shape (3, 5): the additive errors of the encoder y1, encoder y2 and interferometer
        readings, each (offset, slope, amplitude, wavenumber, phase) of its position: an encoder
        reads y_i - e_i(y_i), the interferometer theta_gx + theta_gx^0(stage y)."""
        lanes = np.vstack([self.lead[0].lane(lead), self.lead[1].lane(lead), self.guideway_pitch.lane()])
        lanes[:2, :3] *= -1.0
        return lanes

    def feedback_map(self) -> np.ndarray:
        """S (5, 5): the readings the controllers use, S z. Identity for ``"scales"``; for
        ``"encoders"`` the scale channels carry the encoders."""
        S = np.eye(5)
        if self.feedback == "encoders":
            S[2, 2] = S[3, 3] = 0.0
            S[2, 0] = S[3, 1] = 1.0
        return S

    def design_rig(self, rig: RigParameters) -> RigParameters:
        """``rig`` with its friction and stiffness off by ``design_friction`` and ``design_stiffness``."""
        changes = {}
        if any(self.design_friction) and rig.friction is not None:
            changes["friction"] = {
                a: {**rig.friction[a].to_dict(), **{k: getattr(rig.friction[a], k) * (1.0 + f) for k in ("F_C", "F_S", "F_v")}}
                for a, f in zip(AXES, self.design_friction)}
        if self.design_stiffness:
            changes.update({k: getattr(rig, k) * (1.0 + self.design_stiffness) for k in ("k_e1", "k_e2", "k_bx", "k_bz")})
        return rig.with_changes(**changes) if changes else rig


#: A run without any of them.
NO_ERRORS = ErrorSources()
