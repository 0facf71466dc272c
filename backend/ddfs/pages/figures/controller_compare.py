"""``controller_compare`` views: Table 7's layout (rows: maximum and average tracking and
synchronous errors; a column per controller, in µm), the runs' other figures per controller,
the synchronous error of each controller against time, and the printed Table 7 beside them
when the rig is the paper's machine."""

from __future__ import annotations

from ddfs.jobs.kinds.controller_compare import ControllerCompareResult, ControllerRow
from ddfs.pages.figures.numbers import scaled, significant
from ddfs.pages.figures.spec import Column, Table, ViewJob, Views, axis, colour, column, figure
from ddfs.pages.figures.units import MM, UM
from ddfs.science import paper

PALETTE = ("measured", "model", "model2", "selected", "axis_y2")
#: Table 7's rows: (result field, the paper's row name).
TABLE7_ROWS = (("tracking_max", "max tracking error"), ("sync_max", "max synchronous error"),
               ("tracking_avg", "avg tracking error"), ("sync_avg", "avg synchronous error"))
#: The ratio column is drawn when both of Table 7's controllers ran.
RATIO = ("ccsmc", "nccsmc")


def paper_table7() -> Table:
    rows = [{**r, "ratio": r["ccsmc_um"] / r["nccsmc_um"]} for r in paper.TABLE7]
    return Table(id="paper_table7", title="Table 7 as printed (the paper's bench, sinusoidal trajectory)",
                 columns=[Column(key="row", label="Error"), Column(key="nccsmc_um", label="NCCSMC", unit=UM.unit),
                          Column(key="ccsmc_um", label="Dynamic model-based CCSMC", unit=UM.unit),
                          Column(key="ratio", label="CCSMC / NCCSMC", unit="", digits=3)],
                 rows=rows, note="Printed data, not computed here (the ratio is computed from the printed numbers).", collapsed=True)


def table7(r: ControllerCompareResult) -> Table:
    by = {row.controller: row for row in r.rows}
    rows = []
    for key, name in TABLE7_ROWS:
        row = {"row": name, **{c: UM(getattr(x, key)) for c, x in by.items()}}
        if all(c in by for c in RATIO):
            row["ratio"] = getattr(by[RATIO[0]], key) / getattr(by[RATIO[1]], key)
        rows.append(row)
    columns = [Column(key="row", label="Error")] + [Column(key=c, label=c.upper(), unit=UM.unit, digits=4) for c in by]
    if all(c in by for c in RATIO):
        columns.append(Column(key="ratio", label="CCSMC / NCCSMC", unit="", digits=3))
    return Table(id="table7", title=f"Simulated, Table 7's layout (X_g = {scaled(r.X_g, MM)}, Z_g = {scaled(r.Z_g, MM)})",
                 rows=rows, columns=columns,
                 note="Max tracking: the worse axis; avg tracking: the mean of both axes' mean absolute errors; avg is the mean "
                      "absolute value over the run.")


def details(r: ControllerCompareResult) -> Table:
    return Table(id="controllers", title="Each controller's run", rows=[
        {"controller": row.controller, "pitch_max": row.pitch_max, "spectral_radius": row.spectral_radius,
         "gains": ", ".join(f"{k} = {significant(v)}" for k, v in row.gains.items())} for row in r.rows],
        columns=[Column(key="controller", label="Controller"), column("pitch_max", "Max pitch", model=ControllerRow, digits=4),
                 column("spectral_radius", "Spectral radius of the linearised loop", model=ControllerRow, digits=6),
                 Column(key="gains", label="Gains (SI)")], collapsed=True)


def build(job: ViewJob) -> Views:
    r: ControllerCompareResult = job.result
    traces = [{"type": "scatter", "mode": "lines", "name": name.upper(), "x": s.time, "y": UM(s.sync),
               "line": {"color": colour(PALETTE[i % len(PALETTE)]), "width": 1.2}} for i, (name, s) in enumerate(r.series.items())]
    tracking = [{"type": "scatter", "mode": "lines", "name": f"{name.upper()} {axis_name}", "x": s.time, "y": UM(getattr(s, key)),
                 "line": {"color": colour(PALETTE[i % len(PALETTE)]), "width": 1.2, "dash": "solid" if axis_name == "y1" else "dot"}}
                for i, (name, s) in enumerate(r.series.items()) for axis_name, key in (("y1", "tracking_y1"), ("y2", "tracking_y2"))]
    sync = figure("sync", "Synchronous error y2 - y1 per controller (Fig. 20-21)", traces, x=axis("time", "s"),
                  y=axis("synchronous error y2 - y1", UM.unit))
    track = figure("tracking", "Tracking error per axis and controller", tracking, x=axis("time", "s"), y=axis("tracking error", UM.unit),
                   fold="Tracking errors")
    printed = job.rig is not None and paper.is_paper_machine(job.rig)
    return Views(figures=[sync, track], tables=[table7(r)] + ([paper_table7()] if printed else []) + [details(r)])
