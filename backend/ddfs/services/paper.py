"""The paper beside DDFS Lab for its rig: printed Tables 3-7 and the Fig. 10-12 end points beside
what DDFS Lab computes, for each reading of the paper rig (see docs/paper-notes.md). Tables 3-4
and the figures' end points are reproduced; Tables 5-7 are simulated beside the printed values,
which the model does not reach (section 14 of the notes says why).

Shared by ``ddfs paper`` and the paper page. The computation takes seconds (the Z_g = 0
update runs several fits), so it is done once per installation and kept in the data folder
(:mod:`ddfs.storage.computed`).
"""

from __future__ import annotations

import os

from ddfs.ingest.csv_writer import rows_csv
from ddfs.jobs.units import PERCENT
from ddfs.science.comparison.paper_calibration import Calibration, calibrate
from ddfs.science.comparison.paper_evidence import nccsmc_damping_evidence, pid_compliance_evidence
from ddfs.science.comparison.paper_simulated import SIMULATED
from ddfs.science.comparison.paper_tables import PaperReproduction, reproduce_paper
from ddfs.services.rigs import preset_parameters
from ddfs.storage.computed import stored

__all__ = ["paper_rigs", "reproduction", "as_text", "as_csv", "calibration", "calibration_lines", "calibration_csv",
           "nccsmc_evidence", "compliance_evidence"]


def paper_rigs(*, computed_dir: str | os.PathLike | None = None) -> list[tuple[str, object]]:
    """The readings of the paper rig shown side by side, (name, RigParameters); their fits kept
    in ``computed_dir`` (:func:`~ddfs.services.rigs.preset_parameters`)."""
    return [("paper preset (reflected rotor inertia; fitted to Table 3 and Figs. 10-12)",
             preset_parameters("paper", computed_dir=computed_dir)),
            ("paper_nut_mass preset (nut masses only; stiffnesses fitted to Table 3)",
             preset_parameters("paper_nut_mass", computed_dir=computed_dir))]


def reproduction(*, computed_dir: str | os.PathLike | None = None) -> PaperReproduction:
    """The paper reproduced for :func:`paper_rigs`, computed once per process and, with
    ``computed_dir``, once per installation."""

    def compute() -> PaperReproduction:
        return reproduce_paper(paper_rigs(computed_dir=computed_dir), simulated=SIMULATED)

    return stored("paper-reproduction", compute, expected=PaperReproduction, folder=computed_dir)


def calibration(*, computed_dir: str | os.PathLike | None = None) -> list[Calibration]:
    """Tables 5-7 calibrated on the paper preset (:mod:`ddfs.science.comparison.paper_calibration`),
    computed once like :func:`reproduction`."""

    def compute() -> list[Calibration]:
        return calibrate(paper_rigs(computed_dir=computed_dir)[0][1])

    return stored("paper-calibration", compute, expected=list, folder=computed_dir)


def nccsmc_evidence(*, computed_dir: str | os.PathLike | None = None) -> dict:
    """Table 7's NCCSMC with Table 2's motor damping as printed, equal and exchanged, on the paper
    preset (:func:`~ddfs.science.comparison.paper_evidence.nccsmc_damping_evidence`), computed once."""

    def compute() -> dict:
        return nccsmc_damping_evidence(paper_rigs(computed_dir=computed_dir)[0][1])

    return stored("paper-nccsmc-evidence", compute, expected=dict, folder=computed_dir)


def compliance_evidence(*, computed_dir: str | os.PathLike | None = None) -> dict:
    """Table 6's P-PI loop's synchronous compliance on the paper preset, with the study's gains and a
    quarter of them (:func:`~ddfs.science.comparison.paper_evidence.pid_compliance_evidence`), computed once."""

    def compute() -> dict:
        return pid_compliance_evidence(paper_rigs(computed_dir=computed_dir)[0][1])

    return stored("paper-compliance-evidence", compute, expected=dict, folder=computed_dir)


def calibration_csv(cals: list[Calibration]) -> str:
    """One line per calibrated cell: table, row, column, unit, printed, before, after, and the
    table's fitted sources."""
    return rows_csv(["table", "row", "column", "unit", "printed", "before", "after", "sources"],
                    ([c.table, x["row"], x["column"], x["unit"], x["printed"], x["before"], x["after"],
                      "; ".join(f"{k} = {v}" for k, v in c.sources.items())] for c in cals for x in c.cells))


def calibration_lines(cals: list[Calibration]) -> list[str]:
    """The calibration as text: per table its fitted sources, then every cell before and after."""
    lines = ["Not a reproduction -- the paper preset calibrated: error sources fitted to the printed Tables 5-7", ""]
    for c in cals:
        lines.append(f"{c.table}: fitted " + ", ".join(
            f"{k} = {', '.join(f'{x:.4g}' for x in v) if isinstance(v, list) else f'{v:.4g}'}"
            f" ({'plausible' if c.within_plausible[k] else 'NOT plausible'})" for k, v in c.sources.items()))
        width = max(len(x["row"]) for x in c.cells)
        lines.append(f"  {'row':{width}}  {'column':14}  {'printed':>10}  {'before':>10}  {'after':>10}  unit")
        for x in c.cells:
            lines.append(f"  {x['row']:{width}}  {x['column']:14}  {_num(x['printed']):>10}  {_num(x['before']):>10}  "
                         f"{_num(x['after']):>10}  {x['unit']}")
        lines += ["", f"  {c.summary}", ""]
    return lines


def _num(x, digits=4) -> str:
    if x is None:
        return "-"
    return f"{x:.{digits}g}"


def as_csv(rep: PaperReproduction) -> str:
    """One line per cell: table, rig, row, column, unit, printed, computed (DDFS Lab's model or
    simulation), relative difference, ratio computed / printed, the cell recomputed from other
    printed values (no model in it), note."""
    return rows_csv(["table", "rig", "row", "column", "unit", "printed", "computed", "relative_difference", "ratio",
                     "recomputed_from_printed", "note"],
                    ([t.table, t.rig, c.row, c.column, c.unit, c.printed, c.computed, c.relative_difference, c.ratio,
                      c.recomputed, c.note] for t in rep.tables for c in t.cells))


def as_text(rep: PaperReproduction) -> str:
    """The paper beside DDFS Lab as plain text tables, one block per table and rig, then the
    prediction. Tables 5-7 carry the ratio DDFS Lab / printed and, in a column of their own, the
    cells recomputed from other printed values."""
    lines = []
    for t in rep.tables:
        lines += [f"{t.table} -- {t.rig}", ""]
        width = max(len(c.row) for c in t.cells)
        cwidth = max(len(c.column) for c in t.cells)
        simulated = t.table in SIMULATED
        extra = f"  {'ratio':>8}  {'printed ratio, recomputed':>25}" if simulated else ""
        lines.append(f"  {'row':{width}}  {'column':{cwidth}}  {'printed':>10}  {'DDFS Lab':>10}  {'rel. diff':>9}{extra}  unit")
        for c in t.cells:
            diff = "-" if c.relative_difference is None else f"{PERCENT(c.relative_difference):+.2f} %"
            more = f"  {_num(c.ratio, 3):>8}  {_num(c.recomputed, 4):>25}" if simulated else ""
            lines.append(f"  {c.row:{width}}  {c.column:{cwidth}}  {_num(c.printed):>10}  {_num(c.computed, 6):>10}  {diff:>9}{more}  {c.unit}")
        lines += ["", f"  {t.summary}", ""]
    for p in rep.predictions:
        lines += prediction_lines(p)
    return "\n".join(lines)


def _hz(x) -> str:
    return "-" if x is None else f"{x:.1f} Hz"


def _unit_of(name: str) -> str:
    return "kg m^2" if name.startswith("J_") else "N/m"


def prediction_lines(p: dict) -> list[str]:
    """The Z_g = 0 update's prediction of the 300 mm end points (not in the paper), as text lines."""
    fitted = p["fitted"]
    lines = [f"Not in the paper -- {p['rig']}: updated on Table 4's measured frequencies at Z_g = 0 only, "
             "predicting the measured 300 mm end points", ""]
    lines.append("  fitted (what Z_g = 0 identifies): " + f"k_e1 = k_e2 = {fitted['k_e1']:.4g} N/m, " + ", ".join(
        f"{k} = {v:.4g} {_unit_of(k)}" for k, v in fitted.items() if k not in ("k_e1", "k_e2")))
    lines.append("  identities of the measured frequencies: " + ", ".join(
        f"{i['measured_hz']} Hz {i['role']}" for i in p["identities"]))
    choice = p["choice"]
    lines.append(f"    chosen among {choice['exact']} exact fits of {choice['tried']} assignments by {choice['reason']}")
    lines.append("  at Z_g = 300 mm (X_g = 0), each mode by its identity (pitch: the largest pitch share):")
    for pt in p["points"]:
        head = f"    {pt['mode']:18s} ({pt['name']}, pitch share {pt['pitch_share']:.3f})"
        if pt["measured_hz"] is None:
            lines.append(f"{head}: predicted {_hz(pt['predicted_hz'])} (not measured)")
        else:
            lines.append(f"{head}: measured {_hz(pt['measured_hz'])}, predicted {_hz(pt['predicted_hz'])} "
                         f"(error {PERCENT(pt['prediction_error']):.1f} %), the paper's model {_hz(pt['paper_model_hz'])} "
                         f"(error {PERCENT(pt['paper_model_error']):.1f} %)")
    for u in p["undetermined"]:
        value = "" if u["value"] is None else f" = {u['value']:.4g} {u['unit']}".rstrip()
        lines.append(f"  undetermined by Z_g = 0: {u['parameter']}{value}: {u['how']}")
    measured_modes = [pt["mode"] for pt in p["points"] if pt["measured_hz"] is not None]
    lines.append("  J_gx sensitivity, d ln f / d ln J_gx at 300 mm: " + ", ".join(
        f"{m} {p['j_gx_elasticity'][m]:+.3f}" for m in measured_modes))
    for alt in p["j_gx_span"]:
        lines.append(f"    J_gx {alt['label']} = {alt['J_gx']:.4g} kg m^2 (k_bz = {alt['k_bz']:.4g} N/m, Z_g = 0 still matched to "
                     f"{PERCENT(alt['zg0_max_error']):.1g} %): " + ", ".join(f"{m} {_hz(alt['predicted_hz'][m])}" for m in measured_modes))
    if p.get("implied_J_gx") is not None:
        lines.append(f"  the measured rise of the sum of f^2 from 0 to 300 mm implies J_gx = {p['implied_J_gx']:.4g} kg m^2 with "
                     "these screws (identity of eq. 15: the sum of omega^2 rises by Z_g^2 (k_e1 + k_e2) / J_gx)")
    lines.append(f"  every exact fit ({len(p['alternatives'])}), with its own 300 mm prediction:")
    for alt in p["alternatives"]:
        ids = ", ".join(f"{i['measured_hz']} {i['role']}" for i in alt["identities"])
        ratio = "-" if alt["product_ratio"] is None else f"{alt['product_ratio']:.3f}"
        implied = "-" if alt["implied_J_gx"] is None else f"{alt['implied_J_gx']:.3g} kg m^2"
        lines.append(f"    {'[chosen] ' if alt['chosen'] else ''}{ids}: product ratio {ratio}, implied J_gx {implied}; "
                     "300 mm: " + ", ".join(f"{m} {_hz(alt['predicted_hz'][m])} ({PERCENT(e):.1f} %)" for m, e in alt["errors"].items()))
    lines.append("")
    return lines
