"""``modal_analysis`` view: the modes of the rig's model (table and bar chart) and the Table 3
comparison; the animated mode shapes are on the rig page."""

from __future__ import annotations

from ddfs.jobs.kinds.modal_analysis import ModalAnalysisResult, ModeOut
from ddfs.pages.figures.numbers import significant
from ddfs.pages.figures.spec import Link, Table, ViewJob, Views, axis, colour, column, figure
from ddfs.pages.figures.table3 import table3_table
from ddfs.pages.theme import MODEL_MEANING


def build(job: ViewJob) -> Views:
    r: ModalAnalysisResult = job.result
    where = f"{r.model} model, Z_g = {significant(r.configuration.Z_g)} m, X_g = {significant(r.configuration.X_g)} m"
    modes = Table(id="modes", title=f"Modes ({where})",
                  columns=[column("mode", "Mode"), column("name", "Name"), column("frequency_hz", "Frequency", model=ModeOut, digits=4)],
                  rows=[{"mode": m.index + 1, "name": m.name, "frequency_hz": m.frequency_hz} for m in r.modes])
    elastic = [m for m in r.modes if m.frequency_hz > 0]
    bars = figure("frequencies", "Natural frequencies", [{
        "type": "bar", "name": f"{r.model} model", "x": [f"{m.index + 1}: {m.name}" for m in elastic], "y": [m.frequency_hz for m in elastic],
        "marker": {"color": colour(MODEL_MEANING.get(r.model, "model"))}, "hovertemplate": "%{x}: %{y:.1f} Hz<extra></extra>"}],
        height=360, x=axis("mode", ""), y=axis("natural frequency", model=ModeOut, field="frequency_hz"))
    tables = [modes] + ([table3_table(r.table3)] if r.table3 else [])
    links = [Link(href=f"/rigs/{job.rig_id}#modes", text="Mode shapes and sweeps on the rig page")] if job.rig_id is not None else []
    return Views(figures=[bars], tables=tables, links=links)
