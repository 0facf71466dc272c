"""``controller_compare`` view: Table 7's layout for the simulated controllers, the printed Table 7
beside it, and the synchronous error of each controller against time."""

from __future__ import annotations

from ddfs.jobs.kinds._simulation import Series
from ddfs.jobs.kinds.controller_compare import ControllerCompareResult, ControllerRow
from ddfs.pages.figures.spec import Column, Table, ViewJob, Views, axis, colour, column, figure
from ddfs.science import paper

PALETTE = ("measured", "model", "model2", "selected", "axis_y2")


def paper_table7() -> Table:
    return Table(id="paper_table7", title="Table 7 as printed (experiment, sinusoidal trajectory)",
                 columns=[Column(key="row", label="Error"), Column(key="nccsmc_um", label="NCCSMC", unit="um"),
                          Column(key="ccsmc_um", label="CCSMC", unit="um")],
                 rows=[dict(r) for r in paper.TABLE7])


def build(job: ViewJob) -> Views:
    r: ControllerCompareResult = job.result
    rows = [row.model_dump(exclude={"gains"}) for row in r.rows]
    table = Table(id="table7", title=f"Simulated, Table 7's layout (X_g = {r.X_g:.4g} m, Z_g = {r.Z_g:.4g} m)", rows=rows,
                  columns=[Column(key="controller", label="Controller")] + [
                      column(k, label, model=ControllerRow, digits=4) for k, label in (
                          ("tracking_max", "Max tracking"), ("sync_max", "Max synchronous"), ("tracking_avg", "Avg tracking"),
                          ("sync_avg", "Avg synchronous"), ("pitch_max", "Max pitch"), ("spectral_radius", "Spectral radius"))],
                  note="Tracking max: the worse axis; tracking avg: the mean of both axes' mean absolute errors.")
    traces = [{"type": "scatter", "mode": "lines", "name": name, "x": s.time, "y": s.sync,
               "line": {"color": colour(PALETTE[i % len(PALETTE)]), "width": 1.2}} for i, (name, s) in enumerate(r.series.items())]
    fig = figure("sync", "Synchronous error y2 - y1", traces, x=axis("time", model=Series), y=axis("y2 - y1", model=Series, field="sync"))
    return Views(figures=[fig], tables=[table, paper_table7()])
