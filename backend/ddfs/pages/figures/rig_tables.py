"""The rig page's tables as server-built views: the model's modes at a configuration (with the
Table 3 comparison under the 5-DOF model's) and what changed between two revisions. The page
prints their cells; the change in % is computed here, not in the browser."""

from __future__ import annotations

from typing import Any, Mapping

from ddfs.jobs.kinds.modal_analysis import Table3Row
from ddfs.pages.figures.numbers import cell, significant
from ddfs.pages.figures.spec import MODEL_TITLE, Column, Table, Views
from ddfs.pages.figures.table3 import table3_table
from ddfs.pages.figures.units import PERCENT

__all__ = ["modes_views", "revision_diff_views"]


def modes_views(result: Mapping[str, Any], *, model: str, Z_g: float, X_g: float) -> Views:
    """``result`` is a modes answer (``ddfs.services.dynamics.rig_modes``): the modes table, and
    Table 3's comparison for the 5-DOF model."""
    rows = [{"mode": m["index"] + 1, "name": m["name"], "frequency_hz": m["frequency_hz"]} for m in result["modes"]]
    modes = Table(id="modes", title=f"{MODEL_TITLE.get(model, model)} at Z_g = {significant(Z_g)} m, X_g = {significant(X_g)} m "
                                     f"(rig revision {result['rig_revision']})",
                  columns=[Column(key="mode", label="Mode"), Column(key="name", label="Name"),
                           Column(key="frequency_hz", label="Frequency", unit="Hz", digits=4)], rows=rows, summary_rows=len(rows))
    tables = [modes]
    if result.get("table3"):
        tables.append(table3_table([Table3Row.model_validate(r) for r in result["table3"]]))
    return Views(tables=tables)


def _flat(values: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in values.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, Mapping):
            out.update(_flat(v, key))
        else:
            out[key] = v
    return out


def _per_axis(name: str) -> str:
    """``friction.y1.F_C`` as the parameter schema names it: ``friction.<axis>.F_C``."""
    parts = name.split(".")
    return ".".join([parts[0], "<axis>", *parts[2:]]) if len(parts) > 2 else name


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def revision_diff_views(a: Mapping[str, Any], b: Mapping[str, Any], *, units: Mapping[str, str]) -> Views:
    """The parameters that differ between revisions ``a`` and ``b`` (``{"revision",
    "parameters"}``), nested ones by dotted name, with the change from a to b in %."""
    if a["revision"] == b["revision"]:
        return Views(notes=["Pick two different revisions to see what changed."])
    fa, fb = _flat(a["parameters"]), _flat(b["parameters"])
    rows = []
    for name in sorted(set(fa) | set(fb)):
        va, vb = fa.get(name), fb.get(name)
        if va == vb:
            continue
        change = PERCENT((vb - va) / abs(va)) if _number(va) and _number(vb) and va != 0 else None
        rows.append({"name": name, "unit": units.get(name, units.get(_per_axis(name), "")) or "–",
                     "a": va if _number(va) or va is None else str(va), "b": vb if _number(vb) or vb is None else str(vb),
                     "change": None if change is None else cell(change, f"{'+' if change > 0 else ''}{significant(change, 3)}")})
    table = Table(id="revision_diff", title=f"Revision {a['revision']} against revision {b['revision']}",
                  columns=[Column(key="name", label="Parameter"), Column(key="unit", label="Unit"),
                           Column(key="a", label=f"Revision {a['revision']}", digits=6),
                           Column(key="b", label=f"Revision {b['revision']}", digits=6),
                           Column(key="change", label="Change", unit=PERCENT.unit)], rows=rows, summary_rows=len(rows))
    return Views(tables=[table]) if rows else Views(notes=["The parameters of these revisions are identical."])
