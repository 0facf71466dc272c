"""``sync_compare`` views: Fig. 18 per configuration (the measured y2 - y1 against each model's
simulated trace at the same X_g, in µm over s), Table 6's layout (measured, 5-DOF model, 2-DOF
model and their relative errors, max and avg per configuration), and the printed Table 6 beside
them when the rig is the paper's machine."""

from __future__ import annotations

from ddfs.jobs.kinds.sync_compare import MODELS, SyncCompareResult
from ddfs.pages.figures.numbers import scaled, significant
from ddfs.pages.figures.spec import MODEL_TITLE, Column, Link, Table, ViewJob, Views, axis, colour, figure
from ddfs.pages.figures.units import MM, PERCENT, UM
from ddfs.pages.theme import MODEL_MEANING
from ddfs.science import paper


FOLD_OTHERS = "Fig. 18 at the other positions"


def _where(ratio: float, x_g: float) -> str:
    return f"(l2 - l1)/L = {significant(ratio, 3)} (X_g = {scaled(x_g, MM)})"


def table6(r: SyncCompareResult) -> Table:
    rows = []
    for row in sorted(r.rows, key=lambda x: (x.X_g, x.dataset_id, x.statistic != "max")):
        rows.append({"position": _where(row.l2_minus_l1_over_L, row.X_g), "dataset_id": row.dataset_id,
                     "controller": r.controller_by_dataset.get(str(row.dataset_id)), "statistic": row.statistic.capitalize(),
                     "measured_um": UM(row.measured), "paper_um": UM(row.paper), "paper_percent": PERCENT(row.paper_error),
                     "two_dof_um": UM(row.two_dof), "two_dof_percent": PERCENT(row.two_dof_error)})
    controllers = ", ".join(sorted(set(r.controller_by_dataset.values())))
    return Table(id="table6", title=f"Synchronous error y2 - y1, Table 6's layout ({controllers})", rows=rows, columns=[
        Column(key="position", label="Position of the stage"), Column(key="dataset_id", label="Dataset"),
        Column(key="statistic", label="Statistic"),
        Column(key="measured_um", label="Experimental results", unit=UM.unit, digits=3),
        Column(key="paper_um", label="5-DOF DCG model", unit=UM.unit, digits=3),
        Column(key="paper_percent", label="Relative error", unit=PERCENT.unit, digits=3),
        Column(key="two_dof_um", label="Normal 2-DOF model", unit=UM.unit, digits=3),
        Column(key="two_dof_percent", label="Relative error", unit=PERCENT.unit, digits=3)],
        note="Relative error = |model - measured| / measured, as the paper prints it; Avg is the mean absolute value "
             "over the run.")


def paper_table6() -> Table:
    rows = [{**t, "proposed_percent": PERCENT(t["proposed_error"]), "two_dof_percent": PERCENT(t["two_dof_error"]),
             "statistic": t["statistic"].capitalize()} for t in paper.TABLE6]
    return Table(id="paper_table6", title="Table 6 as printed (the paper's bench)", rows=rows, columns=[
        Column(key="position", label="(l2 - l1) / L", unit=""), Column(key="statistic", label="Statistic"),
        Column(key="experiment_um", label="Experimental results", unit=UM.unit), Column(key="proposed_um", label="Proposed DCG model", unit=UM.unit),
        Column(key="proposed_percent", label="Relative error", unit=PERCENT.unit, digits=3), Column(key="two_dof_um", label="Normal 2-DOF model", unit=UM.unit),
        Column(key="two_dof_percent", label="Relative error", unit=PERCENT.unit, digits=3)],
        note="Printed data, not computed here: shown beside this rig's results because it has the paper machine's geometry.",
        collapsed=True)


def fig18(r: SyncCompareResult) -> list:
    """One figure per dataset: measured y2 - y1 and each model's simulation of the same run."""
    out = []
    where = {row.dataset_id: (row.l2_minus_l1_over_L, row.X_g) for row in r.rows}
    for ds_id in sorted(r.series, key=lambda k: (where.get(int(k), (0.0, 0.0))[1], int(k))):
        traces = []
        measured = r.measured.get(ds_id)
        if measured is not None:
            traces.append({"type": "scatter", "mode": "lines", "name": "measured", "x": measured.time, "y": UM(measured.sync),
                           "line": {"color": colour("measured"), "width": 1.2}})
        for model in MODELS:
            s = r.series[ds_id].get(model)
            if s is not None:
                traces.append({"type": "scatter", "mode": "lines", "name": f"{MODEL_TITLE[model]} simulated", "x": s.time,
                               "y": UM(s.sync), "line": {"color": colour(MODEL_MEANING[model]), "width": 1.2}})
        ratio, x_g = where.get(int(ds_id), (None, None))
        at = "" if ratio is None else f" at {_where(ratio, x_g)}"
        # the first run leads; the others are one click away (Fig. 18 draws one position at a time)
        out.append(figure(f"fig18_{ds_id}", f"Synchronous error y2 - y1{at}, dataset {ds_id} ({r.controller_by_dataset[ds_id]})",
                          traces, x=axis("time", "s"), y=axis("synchronous error y2 - y1", UM.unit), height=320,
                          fold=FOLD_OTHERS if out else None,
                          note=None if measured is not None else "This result predates the measured trace: only the simulations are drawn."))
    return out


def build(job: ViewJob) -> Views:
    r: SyncCompareResult = job.result
    printed = job.rig is not None and paper.is_paper_machine(job.rig)
    links = [Link(href=f"/datasets/{ds_id}", text=f"sync_error dataset {ds_id}") for ds_id in sorted(r.series, key=int)]
    return Views(figures=fig18(r), tables=[table6(r)] + ([paper_table6()] if printed else []), links=links)
