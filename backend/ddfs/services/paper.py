"""The paper reproduced for its rig: printed Tables 3-7 and the Fig. 10-12 end points beside
what DDFS Lab computes, for each reading of the paper rig (see docs/paper-notes.md).

Shared by ``ddfs paper`` and the paper page. The computation takes seconds (the Z_g = 0
update runs several fits), so it is done once per installation and kept
(:mod:`ddfs.science.computed_once`).
"""

from __future__ import annotations

from ddfs.ingest.csv_writer import rows_csv
from ddfs.science.comparison.paper_simulated import SIMULATED
from ddfs.science.comparison.paper_tables import PaperReproduction, reproduce_paper
from ddfs.science.computed_once import computed_once
from ddfs.science.presets import paper_preset, paper_preset_nut_mass

__all__ = ["paper_rigs", "reproduction", "as_text", "as_csv"]


def paper_rigs() -> list[tuple[str, object]]:
    """The readings of the paper rig shown side by side, (name, RigParameters)."""
    return [("paper preset (reflected rotor inertia; fitted to Table 3 and Figs. 10-12)", paper_preset()),
            ("paper_nut_mass preset (nut masses only; stiffnesses fitted to Table 3)", paper_preset_nut_mass())]


@computed_once("paper-reproduction")
def reproduction() -> PaperReproduction:
    return reproduce_paper(paper_rigs(), simulated=SIMULATED)


def _num(x, digits=4) -> str:
    if x is None:
        return "-"
    return f"{x:.{digits}g}"


def as_csv(rep: PaperReproduction) -> str:
    """One line per cell: table, rig, row, column, unit, printed, computed, relative difference."""
    return rows_csv(["table", "rig", "row", "column", "unit", "printed", "computed", "relative_difference", "note"],
                    ([t.table, t.rig, c.row, c.column, c.unit, c.printed, c.computed, c.relative_difference, c.note]
                     for t in rep.tables for c in t.cells))


def as_text(rep: PaperReproduction) -> str:
    """The reproduction as plain text tables, one block per table and rig, then the prediction."""
    lines = []
    for t in rep.tables:
        lines += [f"{t.table} -- {t.rig}", ""]
        width = max(len(c.row) for c in t.cells)
        cwidth = max(len(c.column) for c in t.cells)
        lines.append(f"  {'row':{width}}  {'column':{cwidth}}  {'printed':>10}  {'computed':>10}  {'rel. diff':>9}  unit")
        for c in t.cells:
            diff = "-" if c.relative_difference is None else f"{100 * c.relative_difference:+.2f} %"
            lines.append(f"  {c.row:{width}}  {c.column:{cwidth}}  {_num(c.printed):>10}  {_num(c.computed, 6):>10}  {diff:>9}  {c.unit}")
        lines += ["", f"  {t.summary}", ""]
    for p in rep.predictions:
        lines += [f"Not in the paper -- {p['rig']}: updated on Table 4's measured frequencies at Z_g = 0 only, "
                  "predicting the measured 300 mm end points", ""]
        lines.append("  fitted: " + ", ".join(f"{k} = {v:.4g} N/m" for k, v in p["fitted"].items()))
        for pt in p["points"]:
            lines.append(f"  {pt['mode']:18s} measured {pt['measured_hz']:.1f} Hz: predicted {pt['predicted_hz']:.1f} Hz "
                         f"(error {100 * pt['prediction_error']:.1f} %), the paper's model {pt['paper_model_hz']:.1f} Hz "
                         f"(error {100 * pt['paper_model_error']:.1f} %)")
        for u in p["undetermined"]:
            value = "" if u["value"] is None else f" = {u['value']:.4g} {u['unit']}"
            lines.append(f"  undetermined by Z_g = 0: {u['parameter']}{value}: {u['how']}")
        for alt in p["j_gx_span"]:
            lines.append(f"    with J_gx = {alt['J_gx']:.4g} kg m^2 (k_bz = {alt['k_bz']:.4g} N/m, Z_g = 0 still matched to "
                         f"{100 * alt['zg0_max_error']:.1g} %): " + ", ".join(f"{m} {f:.1f} Hz" for m, f in alt["predicted_hz"].items()))
        if p.get("alternatives"):
            lines.append(f"  {len(p['alternatives'])} other exact fit(s) of the four stiffnesses predict: " + "; ".join(
                ", ".join(f"{m} {f:.1f} Hz" for m, f in a["predicted_hz"].items()) for a in p["alternatives"]))
        lines.append("")
    return "\n".join(lines)
