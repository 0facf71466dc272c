"""A built machine: the hidden "truth" a virtual campaign is generated from when it should differ
from the model the way a real bench differs from its drawing.

Relative to the nominal rig (the preset a user starts from):

- joint stiffnesses off by tens of per cent: screw 1 stiffer (+18 %), screw 2 softer (-15 %),
  so the two drives are unequal; guides laterally softer (-25 %) and vertically stiffer (+25 %)
  than assumed (preload, rail mounting);
- friction asymmetric between the axes: drive 2's Coulomb and static friction 30 % and 20 %
  higher, drive 1's viscous coefficient 20 % lower (a tighter gib, different lubrication);
- a Z_g dependence the 5-DOF model cannot follow: the workpieces that raise the centre of
  gravity add their own rotary inertia, J_gx by 12 % and J_gz by 6 % at Z_g = 300 mm
  (growing with Z_g^2, as a body's inertia about a parallel axis does), while the model keeps
  one J_gx and J_gz for every configuration (section 3.2: "the changing of inertia ... is
  assumed to have no related effect").

The deviations are fixed numbers, not random draws, so the demo's truth is the same on every
machine and the comparison pages can be checked against it (``truth.json`` beside each file).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..rig import RigParameters

__all__ = ["BuiltMachine", "built_machine", "STIFFNESS_FACTORS", "FRICTION_FACTORS", "WORKPIECE_INERTIA_AT_300MM"]

#: Built / nominal stiffness (1 = as designed).
STIFFNESS_FACTORS = {"k_e1": 1.18, "k_e2": 0.85, "k_bx": 0.75, "k_bz": 1.25}
#: Built / nominal friction per axis and parameter (eq. 20).
FRICTION_FACTORS = {"y1": {"F_v": 0.8}, "y2": {"F_C": 1.3, "F_S": 1.2}}
#: Relative growth of the stage inertias at Z_g = 0.3 m (scaled with (Z_g / 0.3 m)^2 elsewhere).
WORKPIECE_INERTIA_AT_300MM = {"J_gx": 0.12, "J_gz": 0.06}
_Z_REF_M = 0.3


@dataclass(frozen=True)
class BuiltMachine:
    """The nominal rig, the built one, and the built one at each centre-of-gravity setting."""

    nominal: RigParameters
    built: RigParameters
    workpiece_inertia: dict[str, float] = field(default_factory=lambda: dict(WORKPIECE_INERTIA_AT_300MM))

    def at(self, Z_g: float, X_g: float) -> RigParameters:
        """The built rig with the workpiece that puts the centre of gravity at (Z_g, X_g), m."""
        grow = (float(Z_g) / _Z_REF_M) ** 2
        inertias = {name: getattr(self.built, f"{name}_effective") * (1.0 + share * grow)
                    for name, share in self.workpiece_inertia.items()}
        return self.built.with_changes(Z_g=float(Z_g), X_g=float(X_g), **inertias)

    def to_dict(self) -> dict:
        return {"nominal": self.nominal.to_dict(), "built": self.built.to_dict(),
                "stiffness_factors": dict(STIFFNESS_FACTORS), "friction_factors": {k: dict(v) for k, v in FRICTION_FACTORS.items()},
                "workpiece_inertia_at_300mm": dict(self.workpiece_inertia)}


def built_machine(nominal: RigParameters) -> BuiltMachine:
    """The built machine of a nominal rig (see the module docstring for the deviations)."""
    changes = {name: getattr(nominal, name) * factor for name, factor in STIFFNESS_FACTORS.items()}
    if nominal.friction:
        friction = {}
        for axis, fp in nominal.friction.items():
            d = fp.to_dict()
            for name, factor in FRICTION_FACTORS.get(axis, {}).items():
                d[name] = d[name] * factor
            friction[axis] = d
        changes["friction"] = friction
    return BuiltMachine(nominal=nominal, built=nominal.with_changes(**changes))
