"""The controllers' design model from the bench's identification, with where every number came from.

The model-based controllers (CCSMC's eq. 26-29 use the 5-DOF M and K of eq. 14-15 and the
friction F of eq. 20; every controller scales its gains by the axis masses) are designed on a
*design rig*. Here it is assembled from what the bench identified:

- a rig revision (typically the one ``model_update`` wrote: stiffnesses, masses, inertias,
  geometry fitted to the measured modes; section 3);
- a ``friction_fit`` result: each axis's Stribeck parameters of eq. 20 (F_C, F_S, v_s, delta,
  F_v), with their standard errors;
- a ``mass_identify`` result: each drive's equivalent mass of eq. 21, which carries the reflected
  drive mass and the stage's share at the test's X_g; its nut-side part (the rig's m_y1, m_y2
  of eq. 14) is the identified mass less those two (``implied_nut_mass``).

Each parameter of the resulting rig carries a :class:`Provenance`: its value, unit, source
("rig 3 revision 2", "friction_fit job 12", "mass_identify job 14") and, where the source gave
one, its standard error. The plant a simulation or a tuning runs against may be another rig
(the nominal preset, or the identified model itself): the design model only designs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from ..errors import InvalidInput
from ..jsonable import jsonable
from ..rig import AXES, MODEL_FIELDS, RigParameters, parameter_schema

__all__ = ["Provenance", "DesignModel", "DesignModelError", "design_model", "FRICTION_KEYS"]

#: The eq. 20 parameters a friction fit gives per axis.
FRICTION_KEYS = ("F_C", "F_S", "v_s", "delta", "F_v")

_UNITS = {entry["name"]: entry["unit"] for entry in parameter_schema()}


def _unit(name: str) -> str:
    if name.startswith("friction."):
        return _UNITS[f"friction.<axis>.{name.rsplit('.', 1)[1]}"]
    if name.startswith("motors."):
        return _UNITS[f"motors.<axis>.{name.rsplit('.', 1)[1]}"]
    return _UNITS.get(name, "")


class DesignModelError(InvalidInput):
    """An identification result that cannot make a design model; the message names it."""


@dataclass(frozen=True)
class Provenance:
    """One number of the design model: ``parameter`` (a rig field, ``friction.y1.F_C`` for the
    nested ones), its ``value`` (SI, ``unit``), ``source`` and standard error (None: not given)."""

    parameter: str
    value: float
    unit: str
    source: str
    stderr: float | None = None

    def to_dict(self) -> dict:
        return jsonable({"parameter": self.parameter, "value": self.value, "unit": self.unit, "source": self.source,
                         "stderr": self.stderr})


@dataclass(frozen=True)
class DesignModel:
    """The design rig and the provenance of each of its numbers (module docstring)."""

    rig: RigParameters
    provenance: tuple[Provenance, ...]

    def to_dict(self) -> dict:
        return {"rig": self.rig.to_dict(), "provenance": [p.to_dict() for p in self.provenance]}


def _finite_number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value or value in (float("inf"), float("-inf")):
        raise DesignModelError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def design_model(rig: RigParameters, *, rig_source: str, friction: Mapping[str, Mapping] | None = None,
                 friction_stderr: Mapping[str, Mapping] | None = None, friction_source: str | None = None,
                 nut_masses: Mapping[str, float] | None = None, nut_mass_stderr: Mapping[str, float | None] | None = None,
                 mass_source: str | None = None) -> DesignModel:
    """The design rig: ``rig`` with the identified friction and nut masses put in (module docstring).

    Parameters
    ----------
    rig : RigParameters
        The rig revision the model starts from (M, K, geometry, motors, lead).
    rig_source : str
        Where ``rig`` came from ("rig 3 revision 2").
    friction : mapping, optional
        ``{"y1": {"F_C": N, "F_S": N, "v_s": m/s, "delta": -, "F_v": N s/m}, "y2": {...}}`` (eq. 20),
        e.g. a ``friction_fit`` result's ``axes``; ``friction_stderr`` the same shape (None values
        allowed), ``friction_source`` where it came from.
    nut_masses : mapping, optional
        ``{"y1": kg, "y2": kg}``: the nut-side masses m_y1, m_y2 of eq. 14 (a ``mass_identify``
        result's ``implied_nut_mass``); ``nut_mass_stderr`` their standard errors, ``mass_source``
        where they came from.

    Returns
    -------
    DesignModel
        Every field of :data:`~ddfs.science.rig.MODEL_FIELDS` the rig has a number for, the screw
        lead, each axis's friction and motor parameters, each with its provenance.

    Raises
    ------
    DesignModelError
        A friction or mass result without an axis, a value that is not a finite number, or a
        result that makes an invalid rig (the rig's own message, naming the field).
    """
    changes: dict = {}
    from_result: dict[str, tuple[str, float | None]] = {}
    if friction is not None:
        if not friction_source:
            raise DesignModelError("a friction result needs its source (friction_source)")
        params = {}
        for axis in AXES:
            if axis not in friction:
                raise DesignModelError(f"the friction result has no axis {axis} (it has {sorted(friction)})")
            params[axis] = {k: _finite_number(friction[axis].get(k), f"friction {axis} {k}") for k in FRICTION_KEYS}
            for k in FRICTION_KEYS:
                se = ((friction_stderr or {}).get(axis) or {}).get(k)
                from_result[f"friction.{axis}.{k}"] = (friction_source, None if se is None else float(se))
        changes["friction"] = params
    if nut_masses is not None:
        if not mass_source:
            raise DesignModelError("a mass result needs its source (mass_source)")
        for axis in AXES:
            value = nut_masses.get(axis)
            if value is None:
                raise DesignModelError(f"the mass result has no nut-side mass for axis {axis}")
            name = f"m_{axis}"
            changes[name] = _finite_number(value, f"nut-side mass {name}")
            se = (nut_mass_stderr or {}).get(axis)
            from_result[name] = (mass_source, None if se is None else float(se))
    try:
        out = rig.with_changes(**changes) if changes else rig
    except InvalidInput as exc:
        raise DesignModelError(f"the identified values make an invalid design rig: {exc}") from None
    rows = []
    for name in MODEL_FIELDS + ("lead",):
        value = getattr(out, name)
        if value is None:
            continue
        source, se = from_result.get(name, (rig_source, None))
        rows.append(Provenance(name, float(value), _unit(name), source, se))
    for group, keys in (("friction", FRICTION_KEYS), ("motors", ("J", "B", "k_t", "k_a"))):
        table = getattr(out, group)
        if table is None:
            continue
        for axis in AXES:
            for k in keys:
                name = f"{group}.{axis}.{k}"
                source, se = from_result.get(name, (rig_source, None))
                rows.append(Provenance(name, float(getattr(table[axis], k)), _unit(name), source, se))
    return DesignModel(rig=out, provenance=tuple(rows))
