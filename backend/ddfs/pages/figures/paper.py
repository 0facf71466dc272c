"""The paper page's views: every printed table beside what DDFS Lab computes for each reading of
the paper rig, Figs. 10-12 redrawn from the model with the printed end points, and the Z_g = 0
update's prediction of the measured 300 mm end points (not in the paper)."""

from __future__ import annotations

import re

import numpy as np

from ddfs.pages.figures.spec import Column, Figure, Table, Views, axis, colour, figure
from ddfs.pages.figures.units import MM, PERCENT
from ddfs.science import paper
from ddfs.science.comparison.paper_tables import FIGURE_Z_G_M, PaperReproduction
from ddfs.science.dynamics import sweep

_DASHES = ("solid", "dash", "dot", "dashdot")
_POINTS = 121


def _micro(text: str | None) -> str | None:
    """The science's plain-text "um", "urad" as the pages spell them: µm, µrad (one spelling)."""
    return None if text is None else re.sub(r"\bu(m|rad)\b", r"µ\1", text)


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in text.lower()).strip("_")


#: Tables whose DDFS Lab cells are simulated, not reproduced: shown with the ratio to the printed
#: value and the cells recomputed from other printed values in a column of their own.
SIMULATED_TABLES = ("Table 5", "Table 6", "Table 7")


def cell_tables(rep: PaperReproduction) -> list[Table]:
    out = []
    for t in rep.tables:
        simulated = t.table in SIMULATED_TABLES
        columns = [Column(key="row", label="Row"), Column(key="column", label="Column"), Column(key="unit", label="Unit"),
                   Column(key="printed", label="Printed", digits=5),
                   Column(key="computed", label="DDFS Lab, simulated" if simulated else "DDFS Lab", digits=6),
                   Column(key="difference", label="Relative difference", unit=PERCENT.unit, digits=3)]
        if simulated:
            columns += [Column(key="ratio", label="Ratio DDFS Lab / printed", unit="", digits=3),
                        Column(key="recomputed", label="Printed ratio, recomputed (from printed values, no model)", digits=4)]
        title = f"{t.table} beside a simulation (not a reproduction): {t.rig}" if simulated else f"{t.table}: {t.rig}"
        out.append(Table(id=f"{_slug(t.table)}_{_slug(t.rig)}", title=title, note=_micro(t.summary),
                         columns=columns + [Column(key="note", label="How")],
                         rows=[{"row": c.row, "column": c.column, "unit": _micro(c.unit) or "–", "printed": c.printed,
                                "computed": c.computed,
                                "difference": PERCENT(c.relative_difference),
                                **({"ratio": c.ratio, "recomputed": c.recomputed} if simulated else {}), "note": c.note}
                               for c in t.cells]))
    return out


def prediction_tables(rep: PaperReproduction) -> list[Table]:
    """Per reading: the 300 mm prediction per mode (its identity and pitch share first), then every
    exact assignment of Table 4's measured frequencies to mode identities with its own prediction."""
    out = []
    for p in rep.predictions:
        rows = [{"mode": pt["mode"], "name": pt["name"], "pitch_share": pt["pitch_share"], "measured": pt["measured_hz"],
                 "predicted": pt["predicted_hz"],
                 "prediction_error": PERCENT(pt["prediction_error"]),
                 "paper_model": pt["paper_model_hz"],
                 "paper_error": PERCENT(pt["paper_model_error"])} for pt in p["points"]]
        fitted = p["fitted"]
        span = "; ".join(f"{a['label']} ({a['J_gx']:.3g} kg m^2): " + ", ".join(
            f"{m} {f:.1f} Hz" for m, f in a["predicted_hz"].items() if m in ("axial and torsion", "pitch and torsion"))
            for a in p["j_gx_span"])
        implied = ("" if p.get("implied_J_gx") is None else
                   f" The measured rise of the sum of f^2 from 0 to 300 mm implies J_gx = {p['implied_J_gx']:.3g} kg m^2 with these screws.")
        out.append(Table(
            id=f"zg0_prediction_{_slug(p['rig'])}",
            title=f"Not in the paper: updated at Z_g = 0 only, predicting 300 mm ({p['rig']})",
            columns=[Column(key="mode", label="Mode"), Column(key="name", label="Model's name at 300 mm"),
                     Column(key="pitch_share", label="Pitch share", unit="", digits=3),
                     Column(key="measured", label="Measured at 300 mm", unit="Hz", digits=4),
                     Column(key="predicted", label="Predicted", unit="Hz", digits=4),
                     Column(key="prediction_error", label="Prediction error", unit=PERCENT.unit, digits=3),
                     Column(key="paper_model", label="Paper's model", unit="Hz", digits=4),
                     Column(key="paper_error", label="Paper's model error", unit=PERCENT.unit, digits=3)],
            rows=rows,
            note=("Fitted to Table 4's measured 51.7, 136.2, 284.4 and 302.2 Hz at Z_g = 0, what Z_g = 0 identifies: "
                  f"k_e1 = k_e2 = {fitted['k_e1']:.4g} N/m, k_bx = {fitted['k_bx']:.4g} N/m, k_bz = {fitted['k_bz']:.4g} N/m, "
                  f"J_gz = {fitted['J_gz']:.4g} kg m^2. Identities: "
                  + ", ".join(f"{i['measured_hz']} Hz {i['role']}" for i in p["identities"])
                  + f", chosen among {p['choice']['exact']} exact fits by {p['choice']['reason']}. "
                  + " ".join(f"{u['parameter']}: {u['how']}." for u in p["undetermined"])
                  + f" J_gx {span}." + implied)))
        out.append(Table(
            id=f"zg0_alternatives_{_slug(p['rig'])}",
            title=f"Every exact fit of Table 4's Z_g = 0 frequencies, with its own 300 mm prediction ({p['rig']})",
            collapsed=True,
            columns=[Column(key="chosen", label="Chosen"), Column(key="identities", label="Identities (Hz)"),
                     Column(key="product_ratio", label="Product test (1: consistent)", unit="", digits=4),
                     Column(key="implied_J_gx", label="Implied J_gx", unit="kg m^2", digits=3),
                     Column(key="axial", label="Axial at 300 mm", unit="Hz", digits=4),
                     Column(key="pitch", label="Pitch at 300 mm", unit="Hz", digits=4)],
            rows=[{"chosen": "yes" if a["chosen"] else "", "identities": ", ".join(f"{i['measured_hz']} {i['role']}" for i in a["identities"]),
                   "product_ratio": a["product_ratio"], "implied_J_gx": a["implied_J_gx"],
                   "axial": a["predicted_hz"]["axial and torsion"], "pitch": a["predicted_hz"]["pitch and torsion"]}
                  for a in p["alternatives"]],
            note="The product of the non-zero natural frequencies does not depend on Z_g (eq. 15); the product test compares "
                 "the measured 112.9 x 361.7 Hz at 300 mm with what each fit gives those two modes' identities at Z_g = 0."))
    return out


def trend_figure(rep: PaperReproduction, rigs) -> Figure:
    """Figs. 10-12 redrawn: each reading's four elastic modes over Z_g 0-300 mm (X_g = 0), the
    printed model and measured end points, and Table 4's measured frequencies at Z_g = 0."""
    grid = np.linspace(*FIGURE_Z_G_M, _POINTS)
    traces = []
    for k, (name, params) in enumerate(rigs):
        sw = sweep(params.with_changes(X_g=0.0), {"Z_g": grid})
        for r in range(1, sw.frequencies_hz.shape[-1]):
            traces.append({"type": "scatter", "mode": "lines", "name": name, "legendgroup": name, "showlegend": r == 1,
                           "x": MM(grid).round(3).tolist(), "y": np.round(sw.frequencies_hz[:, r], 3).tolist(),
                           "line": {"color": colour("model"), "dash": _DASHES[k % len(_DASHES)], "width": 1.8},
                           "hovertemplate": f"{sw.names[r]}: %{{y:.1f}} Hz at %{{x:.0f}} mm<extra>{name}</extra>"})
    for source, meaning, symbol in (("model", "model", "diamond"), ("experiment", "measured", "circle")):
        pts = [(z, f, t["mode"]) for t in paper.FIGURE_TRENDS if t["source"] == source for z, f in zip(t["Z_g_m"], t["frequency_hz"])]
        traces.append({"type": "scatter", "mode": "markers", "name": f"printed {source} end points (section 3.2)",
                       "x": [MM(z) for z, _, _ in pts], "y": [f for _, f, _ in pts], "text": [m for _, _, m in pts],
                       "marker": {"color": colour(meaning), "symbol": symbol, "size": 11, "line": {"width": 1, "color": "#222"}},
                       "hovertemplate": "%{text}: %{y} Hz at %{x} mm<extra></extra>"})
    traces.append({"type": "scatter", "mode": "markers", "name": "Table 4 measured (Z_g = 0)",
                   "x": [0.0] * len(paper.TABLE4), "y": [r["measured_hz"] for r in paper.TABLE4],
                   "marker": {"color": colour("measured"), "symbol": "circle-open", "size": 9}})
    return figure("figs_10_12", "Figs. 10-12: natural frequencies against the centre-of-gravity height", traces, height=480,
                  x=axis("centre-of-gravity height Z_g", MM.unit), y=axis("natural frequency", "Hz"),
                  note="Lines: the model of each reading of the paper rig (X_g = 0); markers: the end points the paper's "
                       "text quotes and Table 4's measurements.")


def _sources_text(c) -> str:
    def value(v):
        return ", ".join(f"{x:.3g}" for x in v) if isinstance(v, list) else f"{v:.3g}"
    return "; ".join(f"{k} = {value(v)} ({'within' if c.within_plausible[k] else 'outside'} its plausible range)"
                     for k, v in c.sources.items())


def calibration_tables(cals) -> list[Table]:
    """The calibration study (``ddfs paper --calibration``): per table the fitted error sources and
    every calibrated cell, the printed value beside the model alone (before) and calibrated (after)."""
    out = []
    for c in cals:
        out.append(Table(
            id=f"calibration_{_slug(c.table)}", title=f"{c.table} calibrated, not reproduced: the error sources it implies",
            columns=[Column(key="row", label="Row"), Column(key="column", label="Column"), Column(key="unit", label="Unit"),
                     Column(key="printed", label="Printed", digits=4),
                     Column(key="before", label="Model alone", digits=4),
                     Column(key="ratio_before", label="Model alone / printed", unit="", digits=3),
                     Column(key="after", label="Calibrated", digits=4),
                     Column(key="ratio_after", label="Calibrated / printed", unit="", digits=3)],
            rows=[{"row": x["row"], "column": x["column"], "unit": _micro(x["unit"]), "printed": x["printed"], "before": x["before"],
                   "ratio_before": x.get("ratio_before"), "after": x["after"], "ratio_after": x.get("ratio_after")}
                  for x in c.cells],
            note=_micro(f"Fitted: {_sources_text(c)}. {c.summary}")))
    return out


def nccsmc_table(ev: dict) -> Table:
    """Table 7's NCCSMC with Table 2's motor damping as printed, equal and exchanged: the evidence
    that its near agreement with the printed cells is a coincidence."""
    return Table(
        id="nccsmc_damping", title="Why NCCSMC comes near the printed Table 7: Table 2's motor damping, changed",
        columns=[Column(key="case", label="Rotor damping B"), Column(key="B_y1", label="B, y1", unit="N m s/rad", digits=3),
                 Column(key="B_y2", label="B, y2", unit="N m s/rad", digits=3),
                 Column(key="reflected_y1", label="On axis y1", unit="N s/m", digits=4),
                 Column(key="reflected_y2", label="On axis y2", unit="N s/m", digits=4),
                 Column(key="nc_max", label="NCCSMC synchronous max", unit="µm", digits=3),
                 Column(key="nc_avg", label="NCCSMC synchronous avg", unit="µm", digits=3),
                 Column(key="cc_max", label="CCSMC synchronous max", unit="µm", digits=3)],
        rows=[{"case": r["case"], "B_y1": r["B_y1"], "B_y2": r["B_y2"], "reflected_y1": r["reflected_y1"],
               "reflected_y2": r["reflected_y2"], "nc_max": r["nccsmc"]["sync_max_um"], "nc_avg": r["nccsmc"]["sync_avg_um"],
               "cc_max": r["ccsmc"]["sync_max_um"]} for r in ev["rows"]],
        note=_micro(ev["sentence"]) + " Printed (Table 7, experiment): NCCSMC 12.4 / 3.8 µm.")


def compliance_table(ev: dict) -> Table:
    """Table 6's P-PI loop: the synchronous compliance at Table 6's positions, two gain sets."""
    return Table(
        id="pid_compliance", title="Why Table 6's micrometres are not the P-PI loop's: its synchronous compliance",
        columns=[Column(key="gains", label="Gains"), Column(key="position", label="(l2 - l1) / L", unit="", digits=3),
                 Column(key="at_f0", label=f"At the sinusoid's {ev['f0_hz']:.2f} Hz", unit="nm/N", digits=3),
                 Column(key="band_max", label="Largest up to 10 Hz", unit="nm/N", digits=3)],
        rows=[{"gains": r["gains"], "position": r["position"], "at_f0": r["at_f0_nm_per_n"], "band_max": r["band_max_nm_per_n"]}
              for r in ev["rows"]],
        note=_micro(ev["sentence"]))


def paper_views(rep: PaperReproduction, rigs, *, calibration=(), nccsmc: dict | None = None,
                compliance: dict | None = None) -> Views:
    """The paper page: Figs. 10-12, the Z_g = 0 prediction, every table's cells; then, for Tables
    5-7, the PID loop's compliance, the evidence that NCCSMC's agreement is a coincidence and the
    calibration study."""
    extra = (([compliance_table(compliance)] if compliance else []) + ([nccsmc_table(nccsmc)] if nccsmc else [])
             + calibration_tables(calibration))
    return Views(figures=[trend_figure(rep, rigs)], tables=prediction_tables(rep) + cell_tables(rep) + extra,
                 notes=[f"{len(rigs)} reading(s) of the paper rig: " + "; ".join(n for n, _ in rigs) + ". Printed numbers come from "
                        "ddfs.science.paper (table and row); computed numbers from the dynamics core."])
