"""Validated parameters of one dual-driving feed rig, in SI units.

The 5-DOF model of the paper (eq. 13-16) needs masses, stiffnesses and geometry; everything
else (friction, motors, screw lead, damping) is optional because it is unknown until it has
been identified. Inertias fall back to eq. 22 when they are not given.

Validation collects *all* problems of an input before raising, so that a form or an API
client can show every bad field at once (:class:`RigValidationError`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import numpy as np

from ddfs.science.errors import InvalidInput

__all__ = [
    "RigValidationError",
    "FrictionParameters",
    "MotorParameters",
    "DampingParameters",
    "RigParameters",
    "parameter_schema",
    "MODEL_FIELDS",
    "check_field_values",
    "DRIVE_INERTIA_READINGS",
    "reflected_rotor_mass",
    "PAPER_Z_G",
    "ENVELOPE_X_G_OVER_L",
    "envelope_x_g",
]

AXES = ("y1", "y2")

#: Centre-of-gravity heights of the paper's modal tests (Figs. 10-12) and of Table 5, m: the Z_g
#: a campaign visits, and the default Z_g of a tuning's envelope and of a pitch study's grid.
PAPER_Z_G = (0.0, 0.15, 0.30)
#: Centre-of-gravity offsets a campaign visits and a tuning's envelope spans by default, as
#: fractions of L: X_g = 0, L/4, L/2 (the travel of the slide, |X_g| <= L/2).
ENVELOPE_X_G_OVER_L = (0.0, 0.25, 0.5)


def envelope_x_g(L: float) -> list[float]:
    """The X_g of :data:`ENVELOPE_X_G_OVER_L` on a cross-beam of length ``L`` (m): 0, L/4, L/2, m."""
    return [share * L for share in ENVELOPE_X_G_OVER_L]


def x_g_beyond_half_l(X_g, L):
    """Whether ``|X_g| > L/2`` (m): the centre of gravity past a screw, a lever arm
    l1 = L/2 - X_g or l2 = L/2 + X_g of eq. 5 negative. Scalars or arrays (broadcast); a bool
    or an array of them. The one test of that bound, which every caller words its own way."""
    return np.abs(X_g) > np.asarray(L) / 2.0


def x_g_error(X_g: float, L: float) -> str | None:
    """What is wrong with ``X_g`` on a cross-beam of length ``L`` (m), or None within L/2."""
    return f"|X_g| must be <= L/2 = {float(L) / 2.0!r} m, got {float(X_g)!r}" if x_g_beyond_half_l(X_g, L) else None


#: How a rig describes the drive inertia on the nut DOFs y1, y2 (field ``drive_inertia``):
#:
#: ``"nut_only"``
#:     M11 = m_y1, M22 = m_y2 (eq. 14 with Table 1's 7.5 kg nut masses): the first
#:     preset's reading (nut masses alone), and the meaning of a stored rig that has no ``drive_inertia`` field.
#: ``"reflected_mass"``
#:     M11 = m_y1 + m_r1, M22 = m_y2 + m_r2 with the reflected drive masses given in kg.
#: ``"rotor_and_lead"``
#:     as ``"reflected_mass"`` with m_ri = J_i (2 pi / lead)^2 from the rotor inertia
#:     ``motors.<axis>.J`` (Table 2) and the screw ``lead`` (Table 1's r_g).
#:
#: The reflected readings take y1, y2 as the motor-side coordinates of eq. 1 and 10 (the
#: screw spring runs between y_i and the stage's nut point, eq. 5): the rotor, turning by
#: 2 pi y_i / lead, stores the kinetic energy 1/2 J (2 pi / lead)^2 y_i'^2 on that DOF.
DRIVE_INERTIA_READINGS: tuple[str, ...] = ("nut_only", "reflected_mass", "rotor_and_lead")


def reflected_rotor_mass(J: float, lead: float) -> float:
    """Rotor inertia reflected through the screw onto the linear DOF: J (2 pi / lead)^2.

    Parameters
    ----------
    J : float
        Rotor inertia, kg m^2 (Table 2).
    lead : float
        Screw lead, m per revolution (Table 1's r_g).

    Returns
    -------
    float
        Equivalent linear mass, kg (0.000167 kg m^2 with a 5 mm lead: 263.7 kg).
    """
    return J * (2.0 * math.pi / lead) ** 2


class RigValidationError(InvalidInput):
    """Raised when rig parameters are invalid.

    Attributes
    ----------
    errors : list of dict
        Every problem found, each ``{"field": <dotted name>, "message": <text>}``.
    """

    def __init__(self, errors: list[dict]):
        self.errors = list(errors)
        text = "; ".join(f"{e['field']}: {e['message']}" for e in self.errors)
        super().__init__(f"invalid rig parameters: {text}")


# --------------------------------------------------------------------------------------
# Field specifications. ``kind`` drives validation: "positive" (> 0), "nonnegative" (>= 0),
# "real" (finite), "positive_or_none".
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _FieldSpec:
    name: str
    unit: str
    description: str
    required: bool
    group: str
    kind: str
    default: Any = None


_TOP_FIELDS: tuple[_FieldSpec, ...] = (
    _FieldSpec("m_y1", "kg", "equivalent mass of axis y1 (nut, table share), eq. 14", True, "mass", "positive"),
    _FieldSpec("m_y2", "kg", "equivalent mass of axis y2, eq. 14", True, "mass", "positive"),
    _FieldSpec("m_s", "kg", "mass of the sliding stage, eq. 14", True, "mass", "positive"),
    _FieldSpec("m_r1", "kg", "drive inertia reflected onto y1, J_1 (2 pi / lead)^2, added to m_y1 in eq. 14; only with drive_inertia = 'reflected_mass'", False, "mass", "nonnegative_or_none"),
    _FieldSpec("m_r2", "kg", "drive inertia reflected onto y2, added to m_y2 in eq. 14; only with drive_inertia = 'reflected_mass'", False, "mass", "nonnegative_or_none"),
    _FieldSpec("J_gz", "kg m^2", "yaw inertia of the stage about z; eq. 22 when omitted", False, "mass", "positive_or_none"),
    _FieldSpec("J_gx", "kg m^2", "pitch inertia of the stage about x; eq. 22 when omitted", False, "mass", "positive_or_none"),
    _FieldSpec("k_e1", "N/m", "equivalent axial stiffness of screw drive 1 (eq. 1, 19)", True, "stiffness", "positive"),
    _FieldSpec("k_e2", "N/m", "equivalent axial stiffness of screw drive 2 (eq. 1, 19)", True, "stiffness", "positive"),
    _FieldSpec("k_bx", "N/m", "lateral (x) stiffness of one guide slider block (eq. 10)", True, "stiffness", "positive"),
    _FieldSpec("k_bz", "N/m", "vertical (z) support stiffness of one guide slider block (eq. 10)", True, "stiffness", "positive"),
    _FieldSpec("L", "m", "distance between the two screws", True, "geometry", "positive"),
    _FieldSpec("a", "m", "axial (y) distance between the slider blocks of one rail", True, "geometry", "positive"),
    _FieldSpec("lead", "m", "screw lead (travel per revolution)", False, "geometry", "positive_or_none"),
    _FieldSpec("X_g", "m", "centre-of-gravity offset along x; l1 = L/2 - X_g, l2 = L/2 + X_g (eq. 5), so X_g > 0 is towards screw 1", False, "geometry", "real", 0.0),
    _FieldSpec("Z_g", "m", "centre-of-gravity height above the plane of the screw axes", False, "geometry", "real", 0.0),
)

_FRICTION_FIELDS: tuple[_FieldSpec, ...] = (
    _FieldSpec("F_C", "N", "Coulomb friction (eq. 20)", True, "friction", "nonnegative"),
    _FieldSpec("F_S", "N", "maximum static friction (eq. 20)", True, "friction", "nonnegative"),
    _FieldSpec("v_s", "m/s", "Stribeck velocity (eq. 20)", True, "friction", "positive"),
    _FieldSpec("delta", "", "Stribeck exponent (eq. 20)", False, "friction", "positive", 2.0),
    _FieldSpec("F_v", "N s/m", "viscous friction coefficient (eq. 20)", True, "friction", "nonnegative"),
)

_MOTOR_FIELDS: tuple[_FieldSpec, ...] = (
    _FieldSpec("J", "kg m^2", "rotor inertia (Table 2)", True, "motor", "positive"),
    _FieldSpec("B", "N m s/rad", "rotor viscous damping (Table 2)", True, "motor", "nonnegative"),
    _FieldSpec("k_t", "N m/A", "torque constant (Table 2)", True, "motor", "positive"),
    _FieldSpec("k_a", "A/V", "amplifier gain (Table 2)", True, "motor", "positive"),
)

#: Numeric rig fields that enter M and K and can therefore be swept or fitted.
MODEL_FIELDS: tuple[str, ...] = (
    "m_y1", "m_y2", "m_s", "m_r1", "m_r2", "J_gz", "J_gx", "k_e1", "k_e2", "k_bx", "k_bz", "L", "a", "X_g", "Z_g",
)

_TOP_BY_NAME = {f.name: f for f in _TOP_FIELDS}
_NESTED = ("friction", "motors", "damping")
_CHOICE_FIELDS = ("drive_inertia",)


def parameter_schema() -> list[dict]:
    """Describe every rig field, for forms and documentation.

    Returns
    -------
    list of dict
        One entry per field, ``{"name", "unit", "description", "required", "group",
        "default"}``. Nested fields carry dotted names: ``friction.<axis>.F_C``,
        ``motors.<axis>.J``, ``damping.ratios`` ...
    """
    out = [
        {"name": f.name, "unit": f.unit, "description": f.description, "required": f.required,
         "group": f.group, "default": f.default}
        for f in _TOP_FIELDS
    ]
    out.insert(3, {"name": "drive_inertia", "unit": "", "group": "mass", "required": False, "default": "nut_only",
                   "choices": list(DRIVE_INERTIA_READINGS),
                   "description": "what the nut DOFs y1, y2 carry: 'nut_only' (m_y only, the old reading), "
                                  "'reflected_mass' (m_y + m_r given), 'rotor_and_lead' (m_y + motors.J (2 pi / lead)^2)"})
    for f in _FRICTION_FIELDS:
        out.append({"name": f"friction.<axis>.{f.name}", "unit": f.unit, "description": f.description,
                    "required": False, "group": "friction", "default": f.default})
    for f in _MOTOR_FIELDS:
        out.append({"name": f"motors.<axis>.{f.name}", "unit": f.unit, "description": f.description,
                    "required": False, "group": "motor", "default": None})
    out += [
        {"name": "damping.model", "unit": "", "description": "'modal' (damping ratios per elastic mode) or 'rayleigh' (C = alpha M + beta K)",
         "required": False, "group": "damping", "default": None},
        {"name": "damping.ratios", "unit": "", "description": "modal damping ratios, one per elastic mode in order of frequency, or one value for all",
         "required": False, "group": "damping", "default": None},
        {"name": "damping.alpha", "unit": "1/s", "description": "Rayleigh mass-proportional coefficient", "required": False,
         "group": "damping", "default": None},
        {"name": "damping.beta", "unit": "s", "description": "Rayleigh stiffness-proportional coefficient", "required": False,
         "group": "damping", "default": None},
    ]
    return out


# --------------------------------------------------------------------------------------
# Value checks
# --------------------------------------------------------------------------------------


def _number(value: Any, name: str, kind: str, unit: str, errors: list[dict]) -> float | None:
    """Check one scalar; append an error and return None when it is bad."""
    if value is None:
        if kind in ("positive_or_none", "nonnegative_or_none"):
            return None
        errors.append({"field": name, "message": "must be a number, got None"})
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        errors.append({"field": name, "message": f"must be a number, got {value!r}"})
        return None
    x = float(value)
    if not math.isfinite(x):
        errors.append({"field": name, "message": f"must be finite, got {x!r}"})
        return None
    u = f" {unit}" if unit else ""
    if kind in ("positive", "positive_or_none") and not x > 0:
        errors.append({"field": name, "message": f"must be > 0{u}, got {x!r}"})
        return None
    if kind in ("nonnegative", "nonnegative_or_none") and x < 0:
        errors.append({"field": name, "message": f"must be >= 0{u}, got {x!r}"})
        return None
    return x


def check_field_values(name: str, values: Any) -> list[dict]:
    """Vectorised check of candidate values for one numeric model field (used by sweeps).

    Parameters
    ----------
    name : str
        A name in :data:`MODEL_FIELDS`.
    values : array_like
        Candidate values in the field's SI unit.

    Returns
    -------
    list of dict
        Errors in the :class:`RigValidationError` format (empty when all values are fine).
    """
    if name not in MODEL_FIELDS:
        return [{"field": name, "message": f"is not a numeric model field; choose one of {list(MODEL_FIELDS)}"}]
    spec = _TOP_BY_NAME[name]
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        return [{"field": name, "message": f"values must be numbers, got {values!r}"}]
    errors = []
    if not np.all(np.isfinite(arr)):
        errors.append({"field": name, "message": "values must be finite"})
    elif spec.kind in ("positive", "positive_or_none") and np.any(arr <= 0):
        errors.append({"field": name, "message": f"values must be > 0 {spec.unit}, got min {arr.min()!r}"})
    elif spec.kind == "nonnegative_or_none" and np.any(arr < 0):
        errors.append({"field": name, "message": f"values must be >= 0 {spec.unit}, got min {arr.min()!r}"})
    return errors


# --------------------------------------------------------------------------------------
# Nested parameter groups
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FrictionParameters:
    """Stribeck + Coulomb + viscous friction of one axis (eq. 20), SI units.

    Attributes: ``F_C`` (N), ``F_S`` (N), ``v_s`` (m/s), ``delta`` (-), ``F_v`` (N s/m).
    """

    F_C: float
    F_S: float
    v_s: float
    F_v: float
    delta: float = 2.0

    def to_dict(self) -> dict:
        return {"F_C": self.F_C, "F_S": self.F_S, "v_s": self.v_s, "delta": self.delta, "F_v": self.F_v}


@dataclass(frozen=True)
class MotorParameters:
    """Servo motor of one axis (Table 2): ``J`` (kg m^2), ``B`` (N m s/rad), ``k_t`` (N m/A), ``k_a`` (A/V)."""

    J: float
    B: float
    k_t: float
    k_a: float

    def to_dict(self) -> dict:
        return {"J": self.J, "B": self.B, "k_t": self.k_t, "k_a": self.k_a}


@dataclass(frozen=True)
class DampingParameters:
    """Damping of the model: modal ratios or Rayleigh coefficients.

    Attributes
    ----------
    model : {"modal", "rayleigh"}
    ratios : tuple of float or None
        Modal damping ratios of the elastic modes in order of frequency; a single value applies
        to every elastic mode; when fewer values than modes are given the last one is repeated.
    alpha, beta : float or None
        Rayleigh coefficients, C = alpha M + beta K (alpha in 1/s, beta in s).
    """

    model: str
    ratios: tuple[float, ...] | None = None
    alpha: float | None = None
    beta: float | None = None

    def to_dict(self) -> dict:
        if self.model == "modal":
            return {"model": "modal", "ratios": list(self.ratios or ())}
        return {"model": "rayleigh", "alpha": self.alpha, "beta": self.beta}

    def ratios_for(self, n_elastic: int) -> np.ndarray:
        """Damping ratio of each of ``n_elastic`` elastic modes (modal model only)."""
        r = list(self.ratios or ())
        if len(r) < n_elastic:
            r += [r[-1]] * (n_elastic - len(r))
        return np.asarray(r[:n_elastic], dtype=float)


def _parse_group(data: Any, prefix: str, specs: tuple[_FieldSpec, ...], errors: list[dict]) -> dict | None:
    if not isinstance(data, Mapping):
        errors.append({"field": prefix, "message": f"must be an object, got {data!r}"})
        return None
    names = {s.name for s in specs}
    for key in data:
        if key not in names:
            errors.append({"field": f"{prefix}.{key}", "message": f"unknown field; expected {sorted(names)}"})
    out: dict[str, float] = {}
    ok = True
    for s in specs:
        if s.name not in data:
            if s.default is not None:
                out[s.name] = s.default
                continue
            errors.append({"field": f"{prefix}.{s.name}", "message": f"is required ({s.unit or 'dimensionless'})"})
            ok = False
            continue
        v = _number(data[s.name], f"{prefix}.{s.name}", s.kind, s.unit, errors)
        if v is None:
            ok = False
        else:
            out[s.name] = v
    return out if ok else None


def _parse_per_axis(data: Any, name: str, specs, cls, errors: list[dict]):
    if data is None:
        return None
    if not isinstance(data, Mapping):
        errors.append({"field": name, "message": f"must be an object keyed by axis {list(AXES)}, got {data!r}"})
        return None
    for key in data:
        if key not in AXES:
            errors.append({"field": f"{name}.{key}", "message": f"unknown axis; expected {list(AXES)}"})
    out = {}
    for axis in AXES:
        if axis not in data:
            errors.append({"field": f"{name}.{axis}", "message": "is required when the group is given"})
            continue
        group = _parse_group(data[axis], f"{name}.{axis}", specs, errors)
        if group is not None:
            out[axis] = cls(**group)
    return out if len(out) == len(AXES) else None


def _parse_damping(data: Any, errors: list[dict]) -> DampingParameters | None:
    if data is None:
        return None
    if isinstance(data, DampingParameters):
        return data
    if not isinstance(data, Mapping):
        errors.append({"field": "damping", "message": f"must be an object, got {data!r}"})
        return None
    model = data.get("model")
    if model == "modal":
        extra = set(data) - {"model", "ratios"}
        for key in sorted(extra):
            errors.append({"field": f"damping.{key}", "message": "unknown field for modal damping; expected 'ratios'"})
        ratios = data.get("ratios")
        if isinstance(ratios, (int, float)) and not isinstance(ratios, bool):
            ratios = [ratios]
        if not isinstance(ratios, (list, tuple)) or len(ratios) == 0:
            errors.append({"field": "damping.ratios", "message": f"must be a non-empty list of damping ratios, got {ratios!r}"})
            return None
        vals = []
        for i, r in enumerate(ratios):
            v = _number(r, f"damping.ratios[{i}]", "nonnegative", "", errors)
            if v is not None and v >= 1.0:
                errors.append({"field": f"damping.ratios[{i}]", "message": f"must be < 1 (underdamped modes), got {v!r}"})
                v = None
            vals.append(v)
        if any(v is None for v in vals):
            return None
        return DampingParameters("modal", ratios=tuple(vals))
    if model == "rayleigh":
        extra = set(data) - {"model", "alpha", "beta"}
        for key in sorted(extra):
            errors.append({"field": f"damping.{key}", "message": "unknown field for Rayleigh damping; expected 'alpha', 'beta'"})
        alpha = _number(data.get("alpha", 0.0), "damping.alpha", "nonnegative", "1/s", errors)
        beta = _number(data.get("beta", 0.0), "damping.beta", "nonnegative", "s", errors)
        if alpha is None or beta is None:
            return None
        return DampingParameters("rayleigh", alpha=alpha, beta=beta)
    errors.append({"field": "damping.model", "message": f"must be 'modal' or 'rayleigh', got {model!r}"})
    return None


# --------------------------------------------------------------------------------------
# The parameter type
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RigParameters:
    """Parameters of one DDFS rig, SI units (see :func:`parameter_schema`).

    Build it with :meth:`from_dict`, which validates everything; the constructor itself does
    not validate, so code that builds one directly must pass checked values.
    """

    m_y1: float
    m_y2: float
    m_s: float
    k_e1: float
    k_e2: float
    k_bx: float
    k_bz: float
    L: float
    a: float
    J_gz: float | None = None
    J_gx: float | None = None
    drive_inertia: str = "nut_only"
    m_r1: float | None = None
    m_r2: float | None = None
    lead: float | None = None
    X_g: float = 0.0
    Z_g: float = 0.0
    friction: Mapping[str, FrictionParameters] | None = None
    motors: Mapping[str, MotorParameters] | None = None
    damping: DampingParameters | None = field(default=None)

    # -- inertias -----------------------------------------------------------------------
    @property
    def total_mass(self) -> float:
        """m_y1 + m_y2 + m_s, kg (the paper's D in eq. 35)."""
        return self.m_y1 + self.m_y2 + self.m_s

    @property
    def J_gz_eq22(self) -> float:
        """Yaw inertia from eq. 22, (m_y1 + m_y2 + m_s) L^2 / 12, kg m^2."""
        return self.total_mass * self.L**2 / 12.0

    @property
    def J_gx_eq22(self) -> float:
        """Pitch inertia from eq. 22, (m_y1 + m_y2 + m_s) a^2 / 12, kg m^2."""
        return self.total_mass * self.a**2 / 12.0

    @property
    def J_gz_effective(self) -> float:
        """The yaw inertia the model uses: the given J_gz, else eq. 22 (kg m^2)."""
        return self.J_gz if self.J_gz is not None else self.J_gz_eq22

    @property
    def J_gx_effective(self) -> float:
        """The pitch inertia the model uses: the given J_gx, else eq. 22 (kg m^2)."""
        return self.J_gx if self.J_gx is not None else self.J_gx_eq22

    def reflected_mass(self, axis: str) -> float:
        """The drive mass the model adds to nut DOF ``axis`` ("y1" or "y2"), kg.

        0 for ``drive_inertia = "nut_only"``; m_r1 / m_r2 for ``"reflected_mass"``;
        motors.<axis>.J (2 pi / lead)^2 for ``"rotor_and_lead"`` (see :data:`DRIVE_INERTIA_READINGS`).
        """
        if axis not in AXES:
            raise InvalidInput(f"axis must be one of {list(AXES)}, got {axis!r}")
        if self.drive_inertia == "reflected_mass":
            return float(self.m_r1 if axis == "y1" else self.m_r2)
        if self.drive_inertia == "rotor_and_lead":
            return reflected_rotor_mass(self.motors[axis].J, self.lead)
        return 0.0

    @property
    def m_r1_effective(self) -> float:
        """Drive mass on y1 that the model uses (kg): :meth:`reflected_mass` of "y1"."""
        return self.reflected_mass("y1")

    @property
    def m_r2_effective(self) -> float:
        """Drive mass on y2 that the model uses (kg): :meth:`reflected_mass` of "y2"."""
        return self.reflected_mass("y2")

    def stage_shares(self, X_g: float | None = None) -> dict[str, float]:
        """Share of the stage mass each drive accelerates when both move together, kg.

        A rigid stage accelerated without yaw needs F1 + F2 = m_s a and F1 l1 = F2 l2 about
        the centre of gravity, so drive 1 carries m_s l2 / L and drive 2 m_s l1 / L (each
        m_s / 2 at X_g = 0). ``X_g`` (m) replaces the rig's, e.g. by the X_g of a test.
        """
        x = self.X_g if X_g is None else float(X_g)
        l1, l2 = self.L / 2.0 - x, self.L / 2.0 + x
        return {"y1": self.m_s * l2 / self.L, "y2": self.m_s * l1 / self.L}

    def drive_masses(self, X_g: float | None = None) -> dict[str, float]:
        """Mass each drive accelerates when both move together (the m of eq. 21), kg.

        m_eqi = m_ri + m_yi + stage share (:meth:`stage_shares`): the reflected drive mass of
        the rig's ``drive_inertia`` reading (0 in ``"nut_only"``), the nut-side mass and the
        drive's share of the stage, with the force taken at the motor (2 pi T_M / lead, eq. 34).
        """
        share = self.stage_shares(X_g)
        return {"y1": self.reflected_mass("y1") + self.m_y1 + share["y1"],
                "y2": self.reflected_mass("y2") + self.m_y2 + share["y2"]}

    @property
    def l1(self) -> float:
        """Lever arm of screw 1 about the centre of gravity, L/2 - X_g (m), eq. 5."""
        return self.L / 2.0 - self.X_g

    @property
    def l2(self) -> float:
        """Lever arm of screw 2 about the centre of gravity, L/2 + X_g (m), eq. 5."""
        return self.L / 2.0 + self.X_g

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "RigParameters":
        """Validate ``data`` and build the parameters.

        Raises
        ------
        RigValidationError
            With every problem found: unknown or missing fields, non-numeric or non-finite
            values, non-positive masses, stiffnesses or lengths, ``|X_g| > L/2`` ...
        """
        if not isinstance(data, Mapping):
            raise RigValidationError([{"field": "", "message": f"must be an object, got {type(data).__name__}"}])
        errors: list[dict] = []
        known = set(_TOP_BY_NAME) | set(_NESTED) | set(_CHOICE_FIELDS)
        for key in data:
            if key not in known:
                errors.append({"field": str(key), "message": f"unknown field; expected one of {sorted(known)}"})
        values: dict[str, Any] = {}
        for spec in _TOP_FIELDS:
            if spec.name not in data or (data[spec.name] is None and not spec.required and spec.default is None):
                if spec.required:
                    errors.append({"field": spec.name, "message": f"is required ({spec.unit})"})
                elif spec.default is not None:
                    values[spec.name] = spec.default
                else:
                    values[spec.name] = None
                continue
            v = _number(data[spec.name], spec.name, spec.kind, spec.unit, errors)
            if v is not None or spec.kind in ("positive_or_none", "nonnegative_or_none"):
                values[spec.name] = v
        L, X_g = values.get("L"), values.get("X_g")
        if L is not None and X_g is not None and x_g_beyond_half_l(X_g, L):
            errors.append({"field": "X_g", "message": x_g_error(X_g, L)})
        values["friction"] = _parse_per_axis(_plain(data.get("friction")), "friction", _FRICTION_FIELDS, FrictionParameters, errors)
        values["motors"] = _parse_per_axis(_plain(data.get("motors")), "motors", _MOTOR_FIELDS, MotorParameters, errors)
        values["damping"] = _parse_damping(data.get("damping"), errors)
        values["drive_inertia"] = _check_drive_inertia(data.get("drive_inertia"), values, errors)
        if errors:
            raise RigValidationError(errors)
        return cls(**values)

    def to_dict(self) -> dict:
        """JSON-serialisable SI representation; ``from_dict(p.to_dict()) == p``."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("friction", "motors"):
                out[f.name] = None if v is None else {axis: v[axis].to_dict() for axis in AXES}
            elif f.name == "damping":
                out[f.name] = None if v is None else v.to_dict()
            else:
                out[f.name] = v
        return out

    def with_changes(self, **changes: Any) -> "RigParameters":
        """A validated copy with some fields replaced (raises :class:`RigValidationError`)."""
        data = self.to_dict()
        data.update(changes)
        return RigParameters.from_dict(data)

    def __hash__(self) -> int:  # nested dicts are not hashable; hash the scalar fields
        return hash(tuple(getattr(self, n) for n in MODEL_FIELDS))


def _check_drive_inertia(reading: Any, values: Mapping[str, Any], errors: list[dict]) -> str:
    """Validate the ``drive_inertia`` reading against the fields it needs; return it.

    Absent or None means ``"nut_only"``, so rigs stored before the field existed keep the
    reading they were made with.
    """
    if reading is None:
        reading = "nut_only"
    if reading not in DRIVE_INERTIA_READINGS:
        errors.append({"field": "drive_inertia", "message": f"must be one of {list(DRIVE_INERTIA_READINGS)}, got {reading!r}"})
        return "nut_only"
    given = [n for n in ("m_r1", "m_r2") if values.get(n) is not None]
    if reading == "reflected_mass":
        for n in ("m_r1", "m_r2"):
            if n not in given:
                errors.append({"field": n, "message": "is required (kg) with drive_inertia = 'reflected_mass'"})
    else:
        for n in given:
            errors.append({"field": n, "message": f"is only used with drive_inertia = 'reflected_mass', but drive_inertia is {reading!r}"})
    if reading == "rotor_and_lead":
        if values.get("lead") is None:
            errors.append({"field": "lead", "message": "is required (m) with drive_inertia = 'rotor_and_lead'"})
        if values.get("motors") is None:
            errors.append({"field": "motors", "message": "motors.<axis>.J (kg m^2) are required with drive_inertia = 'rotor_and_lead'"})
    return reading


def _plain(group: Any) -> Any:
    """Turn already-built nested dataclasses back into dicts so they are re-validated."""
    if isinstance(group, Mapping):
        return {k: (v.to_dict() if hasattr(v, "to_dict") else v) for k, v in group.items()}
    return group
