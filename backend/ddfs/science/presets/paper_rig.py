"""The paper's rig as presets: Tables 1 and 2, with what the printed numbers do not give fitted.

Two readings of the paper's eq. 14 are kept (docs/paper-notes.md, section 5):

``paper`` -- rotor inertia reflected onto the nut DOFs (the default preset)
    y1, y2 are read as the motor-side coordinates of eq. 1 and 10: the screw spring runs from
    y_i to the stage's nut point (eq. 5), and the DOF carries the rotor inertia reflected
    through the screw, J (2 pi / lead)^2 = 263.7 and 260.6 kg (Table 2's J, Table 1's 5 mm
    lead), on top of Table 1's m_y1, m_y2. One screw stiffness k_e (eq. 15 has one), k_bx,
    k_bz, J_gz and J_gx are fitted by :func:`~ddfs.science.identification.updating.update_model`
    to Table 3's four frequencies at Z_g = 0, its one printed vector that the model can
    reproduce (w_4, see :data:`~.table3_shapes.TABLE3_SHAPE_USE`), and the model end points of
    Figs. 10-12 at Z_g = 300 mm (text of section 3.2: 147.5 -> 123.7 Hz, 341.6 -> 397.9 Hz,
    48.4 and 317.2 Hz constant).

``paper_nut_mass`` -- the first preset's reading (nut masses alone)
    Table 1's 7.5 kg nut masses alone on the nut DOFs, Table 1's J_gz = 78 and J_gx = 51 kg m^2,
    four stiffnesses fitted to Table 3's frequencies only. It reproduces Table 3 exactly but
    not the Z_g trend of Figs. 10-12, and its 317.2 Hz mode is local to one nut.

Both fits run at first use and are kept for the process (``functools.cache``); the server and
the CLI keep them per installation too (:mod:`ddfs.storage.computed`, through
:data:`PRESET_FITS`).
"""

from __future__ import annotations

import functools
from typing import Callable

import numpy as np

from .. import paper
from ..errors import InvalidInput
from ..identification.updating import MACHINE_TOOL_BOUNDS, Target, TargetMode, UpdateResult, update_model
from ..rig import RigParameters, reflected_rotor_mass
from .table3_shapes import TABLE3_SHAPE_USE, printed_shape

__all__ = ["PRESETS", "PRESET_FITS", "preset", "paper_preset", "paper_preset_fit", "paper_preset_nut_mass",
           "paper_preset_nut_mass_fit", "paper_preset_provenance", "ZG_END_M"]

#: Highest centre of gravity of Figs. 10-12 (m): "changed from 0 to 300 mm" (section 3.2).
ZG_END_M = 0.3

#: Seed of the random starts of both fits (fixed: the presets must not change between runs).
_SEED = 20240

# -- the nut-mass reading (the first preset) ----------------------------------------------
#: Stiffness that starts the nut-mass fit (N/m) and its search box.
_START_STIFFNESS = 1e7
_STIFFNESS_BOUNDS = (1e5, 1e10)
_N_STARTS_NUT_MASS = 16

# -- the reflected-rotor fit --------------------------------------------------------------
#: Fitted fields and their search boxes: stiffnesses of machine-tool screw drives and
#: profile-rail blocks (1e6 .. 1e10 N/m); stage inertias from a tenth of eq. 22 up to
#: well above Table 1's printed values (1 .. 300 kg m^2).
_REFLECTED_BOUNDS = {name: MACHINE_TOOL_BOUNDS[name] for name in ("k_e1", "k_bx", "k_bz", "J_gz", "J_gx")}
_N_STARTS_REFLECTED = 12
#: Weight of the 1 - MAC residual of Table 3's usable printed vector: a MAC shortfall of 0.1
#: costs as much as a 1 % frequency error.
_SHAPE_WEIGHT = 0.1


def _table1(row: str) -> float:
    return paper.printed("Table 1", row).si_value


def _base_rig(drive_inertia: str) -> RigParameters:
    """Tables 1 and 2 as printed (SI), stiffnesses at a placeholder start for the fits."""
    t2 = {row: {axis: paper.printed("Table 2", row, f"Motor {axis}").si_value for axis in ("y1", "y2")}
          for row in ("J", "B", "k_t", "k_a")}
    return RigParameters.from_dict({
        "m_y1": _table1("m_y1"), "m_y2": _table1("m_y2"), "m_s": _table1("m_s"),
        "J_gz": _table1("J_gz"), "J_gx": _table1("J_gx"), "drive_inertia": drive_inertia,
        "k_e1": _START_STIFFNESS, "k_e2": _START_STIFFNESS, "k_bx": _START_STIFFNESS, "k_bz": _START_STIFFNESS,
        "L": _table1("L"), "a": _table1("a"), "lead": _table1("r_g"), "X_g": 0.0, "Z_g": 0.0,
        "friction": {
            "y1": {"F_C": _table1("F_c1"), "F_S": _table1("F_s1"), "v_s": _table1("v_sigma1"), "delta": 2.0, "F_v": _table1("F_v1")},
            "y2": {"F_C": _table1("F_c2"), "F_S": _table1("F_s2"), "v_s": _table1("v_sigma2"), "delta": 2.0, "F_v": _table1("F_v2")},
        },
        "motors": {axis: {row: t2[row][axis] for row in t2} for axis in ("y1", "y2")},
    })


def _table3_target(with_shapes: bool) -> Target:
    """Table 3 at Z_g = X_g = 0, each row paired with the model's mode of the identity the paper's
    name gives it (w_5's "pitch and torsion" is the pitch mode, w_3's "axial and torsion" the
    axial one; docs/paper-notes.md, section 12)."""
    modes = []
    for row in paper.TABLE3:
        use = with_shapes and TABLE3_SHAPE_USE[row["row"]]["fit"]
        modes.append(TargetMode(row["frequency_hz"], row["name"], printed_shape(row) if use else None))
    return Target(modes=tuple(modes), Z_g=0.0, X_g=0.0, label="Table 3", pairing="role")


def _figures_end_target() -> Target:
    """The model's frequencies at Z_g = 300 mm, from the text on Figs. 10-12 (section 3.2).

    123.7 and 397.9 Hz are printed (:data:`ddfs.science.paper.FIGURE_TRENDS`); the low- and
    high-order torsion modes are "constant as the height of center of gravity increased",
    so they keep Table 3's 48.4 and 317.2 Hz.
    """
    trend = {t["mode"]: t["frequency_hz"][1] for t in paper.FIGURE_TRENDS if t["source"] == "model"}
    t3 = {r["row"]: r for r in paper.TABLE3}
    freqs = (0.0, t3["w_2"]["frequency_hz"], trend["axial and torsion"], t3["w_4"]["frequency_hz"],
             trend["pitch and torsion"])
    names = [r["name"] for r in paper.TABLE3]
    return Target(modes=tuple(TargetMode(f, n) for f, n in zip(freqs, names)), Z_g=ZG_END_M, X_g=0.0,
                  label="Figs. 10-12, Z_g = 300 mm", pairing="role")


@functools.cache
def paper_preset_fit() -> UpdateResult:
    """The fit behind :func:`paper_preset` (cached :class:`UpdateResult`).

    Five parameters (k_e1 with k_e2 tied to it, k_bx, k_bz, J_gz, J_gx) against eight
    frequencies (Table 3 and the Z_g = 300 mm end points) and the MAC of Table 3's w_4.
    The product of the non-zero frequencies cannot depend on Z_g (docs/paper-notes.md,
    section 8), while the printed end points change it by -2.3 %, so the fit cannot be exact:
    about 0.4 % rms is the floor.
    """
    base = _base_rig("rotor_and_lead")
    names = ("k_e1", "k_bx", "k_bz", "J_gz", "J_gx")
    return update_model(base, [_table3_target(with_shapes=True), _figures_end_target()], parameters=names,
                        bounds=_REFLECTED_BOUNDS, n_starts=_N_STARTS_REFLECTED, rng=np.random.default_rng(_SEED),
                        ties={"k_e2": "k_e1"}, shape_weight=_SHAPE_WEIGHT)


@functools.cache
def paper_preset_nut_mass_fit() -> UpdateResult:
    """The fit behind :func:`paper_preset_nut_mass`: four stiffnesses to Table 3's frequencies."""
    names = ("k_e1", "k_e2", "k_bx", "k_bz")
    target = Target(modes=tuple(TargetMode(r["frequency_hz"], r["name"]) for r in paper.TABLE3),
                    Z_g=0.0, X_g=0.0, label="Table 3")
    return update_model(_base_rig("nut_only"), [target], parameters=names,
                        bounds={n: _STIFFNESS_BOUNDS for n in names}, n_starts=_N_STARTS_NUT_MASS,
                        rng=np.random.default_rng(_SEED))


def paper_preset() -> RigParameters:
    """The paper rig in the reflected-rotor reading (module docstring); the default preset."""
    return paper_preset_fit().updated


def paper_preset_nut_mass() -> RigParameters:
    """The paper rig in the first preset's reading (nut masses alone; module docstring)."""
    return paper_preset_nut_mass_fit().updated


#: The fit behind each preset of :data:`PRESETS` (the preset is its ``updated`` rig).
PRESET_FITS: dict[str, Callable[[], UpdateResult]] = {"paper": paper_preset_fit, "paper_nut_mass": paper_preset_nut_mass_fit}

#: Named presets: name -> (function, one-line description).
PRESETS: dict[str, tuple[Callable[[], RigParameters], str]] = {
    "paper": (paper_preset, "Tables 1-2 with the rotor inertia reflected onto the nut DOFs, J (2 pi / lead)^2; "
                            "k_e, k_bx, k_bz, J_gz, J_gx fitted to Table 3 and Figs. 10-12"),
    "paper_nut_mass": (paper_preset_nut_mass, "the first preset's reading: Table 1's nut masses alone, "
                                              "four stiffnesses fitted to Table 3's frequencies"),
}


def preset(name: str) -> RigParameters:
    """The preset called ``name`` (a key of :data:`PRESETS`)."""
    try:
        return PRESETS[name][0]()
    except KeyError:
        raise InvalidInput(f"unknown preset {name!r}; presets are {list(PRESETS)}") from None


def paper_preset_provenance(name: str = "paper") -> dict:
    """Where each value of a preset comes from: printed, derived or fitted, and from what.

    Returns
    -------
    dict
        ``{field: {"value", "unit", "provenance", "source", "printed", "interpretation"}}``
        (``provenance`` is "printed", "derived", "fitted" or "assumed") plus a ``"_fit"``
        entry with the fit's cost, residuals, MACs, identifiability and alternatives.
    """
    if name not in PRESETS:
        raise InvalidInput(f"unknown preset {name!r}; presets are {list(PRESETS)}")
    reflected = name == "paper"
    rig = preset(name)
    fit = paper_preset_fit() if reflected else paper_preset_nut_mass_fit()
    fitted_to = ("update_model to Table 3 (48.4, 147.5, 317.2, 341.6 Hz at Z_g = X_g = 0), the MAC of Table 3's "
                 "w_4 vector, and Figs. 10-12's model end points at Z_g = 300 mm (48.4, 123.7, 317.2, 397.9 Hz)"
                 if reflected else "update_model to Table 3 (0, 48.4, 147.5, 317.2, 341.6 Hz at Z_g = X_g = 0)")
    out: dict = {}

    def entry(field, value, unit, provenance, source, pv=None, **extra):
        out[field] = {"value": value, "unit": unit, "provenance": provenance, "source": source,
                      "printed": f"{pv.printed_value} {pv.printed_unit}" if pv else None,
                      "interpretation": pv.interpretation if pv else None, **extra}

    rows = [("m_y1", "m_y1"), ("m_y2", "m_y2"), ("m_s", "m_s"), ("L", "L"), ("a", "a"), ("lead", "r_g")]
    if not reflected:
        rows += [("J_gz", "J_gz"), ("J_gx", "J_gx")]
    for field, row in rows:
        pv = paper.printed("Table 1", row)
        entry(field, getattr(rig, field), pv.si_unit, "printed", f"Table 1, row {row}", pv)
    entry("drive_inertia", rig.drive_inertia, "", "assumed",
          "reading of eq. 1, 10 and 14: the nut DOFs carry the reflected rotor inertia" if reflected
          else "eq. 14 as printed: the nut DOFs carry Table 1's m_y1, m_y2 alone")
    if reflected:
        for axis in ("y1", "y2"):
            J = rig.motors[axis].J
            entry(f"m_r{axis[-1]}", rig.reflected_mass(axis), "kg", "derived",
                  f"J (2 pi / lead)^2 with Table 2's J of motor {axis} ({J} kg m^2) and Table 1's r_g "
                  f"({rig.lead} m): {reflected_rotor_mass(J, rig.lead):.1f} kg")
    k_rows = {"k_e1": "k_e", "k_e2": "k_e", "k_bx": "k_bx", "k_bz": "k_hz"}
    fitted_fields = list(k_rows) + (["J_gz", "J_gx"] if reflected else [])
    for field in fitted_fields:
        row = k_rows.get(field, field)
        pv = paper.printed("Table 1", row)
        source = f"fitted by {fitted_to}"
        if field == "k_e2" and reflected:
            source = "equal to k_e1 (eq. 15 has one k_e), " + source
        extra = {}
        if field in ("J_gz", "J_gx"):
            extra["eq22_value"] = rig.J_gz_eq22 if field == "J_gz" else rig.J_gx_eq22
        entry(field, getattr(rig, field), pv.si_unit, "fitted", source, pv, **extra)
    if not reflected:
        out["J_gz"]["eq22_value"] = rig.J_gz_eq22
        out["J_gx"]["eq22_value"] = rig.J_gx_eq22
    for axis, (fc, fs, vs, fv) in {"y1": ("F_c1", "F_s1", "v_sigma1", "F_v1"), "y2": ("F_c2", "F_s2", "v_sigma2", "F_v2")}.items():
        for field, row in (("F_C", fc), ("F_S", fs), ("v_s", vs), ("F_v", fv)):
            pv = paper.printed("Table 1", row)
            entry(f"friction.{axis}.{field}", getattr(rig.friction[axis], field), pv.si_unit, "printed",
                  f"Table 1, row {row}", pv)
        entry(f"friction.{axis}.delta", 2.0, "", "assumed", "not printed; 2 assumed (Gaussian Stribeck curve)")
        for field in ("J", "B", "k_t", "k_a"):
            pv = paper.printed("Table 2", field, f"Motor {axis}")
            entry(f"motors.{axis}.{field}", getattr(rig.motors[axis], field), pv.si_unit, "printed",
                  f"Table 2, row {field}, {pv.column}", pv)
    out["_fit"] = {"cost": fit.cost, "after": fit.after, "shapes": fit.shapes, "alternatives": fit.alternatives,
                   "pairing": fit.pairing, "unidentifiable": fit.unidentifiable,
                   "weakly_determined": fit.weakly_determined, "uncertainty": fit.uncertainty}
    return out
