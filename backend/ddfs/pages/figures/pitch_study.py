"""``pitch_study`` view: Table 5's layout (simulated and measured maximum pitch), the printed Table 5
beside it, and the simulated maximum pitch over the X_g x Z_g grid."""

from __future__ import annotations

import math

from ddfs.jobs.kinds.pitch_study import PitchStudyResult, Table5Row
from ddfs.pages.figures.spec import Column, Figure, Table, ViewJob, Views, column, with_unit
from ddfs.science import paper


def build(job: ViewJob) -> Views:
    r: PitchStudyResult = job.result
    rows = []
    for row in r.rows:
        d = row.model_dump()
        d["simulated_deg"] = None if row.simulated is None else math.degrees(row.simulated)
        d["measured_deg"] = None if row.measured is None else math.degrees(row.measured)
        rows.append(d)
    table = Table(id="table5", title=f"Maximum pitch error, Table 5's layout ({r.controller}, {r.speed:g} m/s, {r.acceleration:g} m/s^2)",
                  rows=rows, columns=[
                      column("row", "Row"), column("l2_minus_l1_over_L", "(l2 - l1) / L", model=Table5Row, digits=3),
                      column("Z_g", "Z_g", model=Table5Row, digits=3), column("simulated", "Simulated", model=Table5Row, digits=4),
                      column("measured", "Measured", model=Table5Row, digits=4),
                      Column(key="simulated_deg", label="Simulated", unit="deg", digits=4),
                      Column(key="measured_deg", label="Measured", unit="deg", digits=4),
                      column("relative_error", "Rel. error", model=Table5Row, digits=3)],
                  note="Variation rows: the largest max - min over X_g at any Z_g, and over Z_g at any X_g. The printed "
                       "0.52e-3 deg for x is the Z_g = 0 row's spread; its Z_g = 300 mm row spreads by 0.72e-3 deg.")
    printed = Table(id="paper_table5", title="Table 5 as printed", rows=[dict(t) for t in paper.TABLE5] + [dict(t) for t in paper.TABLE5_VARIATION],
                    columns=[Column(key="l2_minus_l1", label="l2 - l1"), Column(key="Z_g_mm", label="Z_g", unit="mm"),
                             Column(key="simulated_deg", label="Simulated", unit="deg"),
                             Column(key="measured_deg", label="Experiment", unit="deg"),
                             Column(key="printed_error", label="Rel. error", unit=""), Column(key="row", label="Row")])
    heat = Figure(id="grid", title="Simulated maximum pitch over the grid", figure={
        "data": [{"type": "heatmap", "x": r.Z_g, "y": r.X_g, "z": r.pitch_max, "colorbar": {"title": {"text": with_unit("pitch", "rad")}}}],
        "layout": {"height": 420, "xaxis": {"title": {"text": with_unit("Z_g", "m")}}, "yaxis": {"title": {"text": with_unit("X_g", "m")}}}})
    return Views(figures=[heat], tables=[table, printed])
