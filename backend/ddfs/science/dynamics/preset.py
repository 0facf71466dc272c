"""The paper's rig as a preset: Table 1 and Table 2, stiffnesses fitted to Table 3.

Masses, inertias, geometry, friction and motor data come from Tables 1 and 2 with the unit
interpretation recorded in :mod:`ddfs.science.paper`. Table 1's stiffness values cannot be
used as printed (N m/rad for axial springs; in any reading they give nothing near Table 3),
so k_e1, k_e2, k_bx and k_bz are *computed*: fitted by
:func:`ddfs.science.identification.updating.update_model` to Table 3's four non-zero
frequencies at Z_g = X_g = 0, at first use, and cached.
"""

from __future__ import annotations

import functools

import numpy as np

from .. import paper
from ..rig import RigParameters
from .modal import modes

__all__ = ["paper_preset", "paper_preset_provenance", "paper_preset_fit", "table3_comparison"]

#: Stiffness used to start the fit (N/m) and the search box, a decade-wide guess for
#: machine-tool screw drives and profile-rail blocks: starts are drawn log-uniformly inside.
_START_STIFFNESS = 1e7
_STIFFNESS_BOUNDS = (1e5, 1e10)
_N_STARTS = 16
_SEED = 20240


def _table1(row: str) -> float:
    return paper.printed("Table 1", row).si_value


def _base_rig() -> RigParameters:
    t2 = {row: {axis: paper.printed("Table 2", row, f"Motor {axis}").si_value for axis in ("y1", "y2")}
          for row in ("J", "B", "k_t", "k_a")}
    return RigParameters.from_dict({
        "m_y1": _table1("m_y1"), "m_y2": _table1("m_y2"), "m_s": _table1("m_s"),
        "J_gz": _table1("J_gz"), "J_gx": _table1("J_gx"),
        "k_e1": _START_STIFFNESS, "k_e2": _START_STIFFNESS, "k_bx": _START_STIFFNESS, "k_bz": _START_STIFFNESS,
        "L": _table1("L"), "a": _table1("a"), "lead": _table1("r_g"), "X_g": 0.0, "Z_g": 0.0,
        "friction": {
            "y1": {"F_C": _table1("F_c1"), "F_S": _table1("F_s1"), "v_s": _table1("v_sigma1"), "delta": 2.0, "F_v": _table1("F_v1")},
            "y2": {"F_C": _table1("F_c2"), "F_S": _table1("F_s2"), "v_s": _table1("v_sigma2"), "delta": 2.0, "F_v": _table1("F_v2")},
        },
        "motors": {axis: {row: t2[row][axis] for row in t2} for axis in ("y1", "y2")},
    })


def _table3_targets():
    from ..identification.updating import Target, TargetMode

    return [Target(modes=tuple(TargetMode(r["frequency_hz"], r["name"]) for r in paper.TABLE3),
                   Z_g=0.0, X_g=0.0, label="Table 3")]


@functools.lru_cache(maxsize=1)
def paper_preset_fit():
    """The model-updating run that gives the preset its stiffnesses (cached UpdateResult)."""
    from ..identification.updating import update_model

    names = ("k_e1", "k_e2", "k_bx", "k_bz")
    return update_model(_base_rig(), _table3_targets(), parameters=names,
                        bounds={n: _STIFFNESS_BOUNDS for n in names}, n_starts=_N_STARTS,
                        rng=np.random.default_rng(_SEED))


def paper_preset() -> RigParameters:
    """The paper rig (Table 1, 2) with stiffnesses fitted to Table 3 (see module docstring)."""
    return paper_preset_fit().updated


def paper_preset_provenance() -> dict:
    """Where each preset value comes from and how its printed unit was read.

    Returns
    -------
    dict
        ``{field: {"value", "unit", "source", "printed", "interpretation"}}`` plus a
        ``"_fit"`` entry with the fit's cost, residuals and alternative solutions.
    """
    rig = paper_preset()
    fit = paper_preset_fit()
    out: dict = {}

    def from_t1(field, row, unit):
        pv = paper.printed("Table 1", row)
        out[field] = {"value": getattr(rig, field), "unit": unit, "source": f"Table 1, row {row}",
                      "printed": f"{pv.printed_value} {pv.printed_unit}", "interpretation": pv.interpretation}

    for field, row in (("m_y1", "m_y1"), ("m_y2", "m_y2"), ("m_s", "m_s"), ("J_gz", "J_gz"), ("J_gx", "J_gx"),
                       ("L", "L"), ("a", "a"), ("lead", "r_g")):
        from_t1(field, row, paper.printed("Table 1", row).si_unit)
    printed_k = {"k_e1": "k_e", "k_e2": "k_e", "k_bx": "k_bx", "k_bz": "k_hz"}
    for field, row in printed_k.items():
        pv = paper.printed("Table 1", row)
        out[field] = {"value": getattr(rig, field), "unit": "N/m",
                      "source": "fitted by update_model to Table 3 (0, 48.4, 147.5, 317.2, 341.6 Hz at Z_g = X_g = 0)",
                      "printed": f"{pv.printed_value} {pv.printed_unit}", "interpretation": pv.interpretation}
    for axis, (fc, fs, vs, fv) in {"y1": ("F_c1", "F_s1", "v_sigma1", "F_v1"), "y2": ("F_c2", "F_s2", "v_sigma2", "F_v2")}.items():
        for field, row in (("F_C", fc), ("F_S", fs), ("v_s", vs), ("F_v", fv)):
            pv = paper.printed("Table 1", row)
            out[f"friction.{axis}.{field}"] = {"value": getattr(rig.friction[axis], field), "unit": pv.si_unit,
                                               "source": f"Table 1, row {row}", "printed": f"{pv.printed_value} {pv.printed_unit}",
                                               "interpretation": pv.interpretation}
        out[f"friction.{axis}.delta"] = {"value": 2.0, "unit": "", "source": "not printed; 2 assumed (Gaussian Stribeck curve)",
                                         "printed": None, "interpretation": "assumption"}
        for field in ("J", "B", "k_t", "k_a"):
            pv = paper.printed("Table 2", field, f"Motor {axis}")
            out[f"motors.{axis}.{field}"] = {"value": getattr(rig.motors[axis], field), "unit": pv.si_unit,
                                             "source": f"Table 2, row {field}, {pv.column}",
                                             "printed": f"{pv.printed_value} {pv.printed_unit}", "interpretation": pv.interpretation}
    out["J_gz"]["eq22_value"] = rig.J_gz_eq22
    out["J_gx"]["eq22_value"] = rig.J_gx_eq22
    out["_fit"] = {"cost": fit.cost, "after": fit.after, "alternatives": fit.alternatives, "pairing": fit.pairing,
                   "unidentifiable": fit.unidentifiable}
    return out


def table3_comparison(params: RigParameters | None = None) -> list[dict]:
    """A rig's modes (the preset's by default) at Z_g = X_g = 0, Table 3's configuration,
    beside Table 3 (and Table 4's measurements).

    Rows pair Table 3 row i with the preset's i-th mode by frequency order (the fit pairs by
    order too, because the model's energy-based names do not reproduce Table 3's names; see
    docs/paper-notes.md).

    Returns
    -------
    list of dict
        ``{"row", "paper_name", "paper_hz", "paper_vector", "model_name", "model_hz",
        "model_shape_scaled", "table4_measured_hz", "model_error_vs_measured",
        "paper_error_vs_measured"}``; model_shape_scaled is the shape scaled to a largest
        component of 1, as Table 3 prints its vectors (mixing m and rad).
    """
    res = modes(params if params is not None else paper_preset(), Z_g=0.0, X_g=0.0)
    measured = {r["predicted_hz"]: r for r in paper.TABLE4}
    rows = []
    for row, mode in zip(paper.TABLE3, res.modes):
        shape = np.array([mode.shape[d] for d in res.dofs])
        scaled = shape / shape[np.argmax(np.abs(shape))]
        t4 = measured.get(row["frequency_hz"])
        rows.append({
            "row": row["row"], "paper_name": row["name"], "paper_hz": row["frequency_hz"],
            "paper_vector": list(row["vector"]), "model_name": mode.name, "model_hz": mode.frequency_hz,
            "model_shape_scaled": scaled.tolist(),
            "table4_row": t4["row"] if t4 else None,
            "table4_measured_hz": t4["measured_hz"] if t4 else None,
            "model_error_vs_measured": abs(mode.frequency_hz - t4["measured_hz"]) / t4["measured_hz"] if t4 else None,
            "paper_error_vs_measured": t4["printed_error"] if t4 else None,
        })
    return rows
