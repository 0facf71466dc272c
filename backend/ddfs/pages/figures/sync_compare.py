"""``sync_compare`` views: Fig. 18 per configuration (the measured y2 - y1 against each model's
simulated trace at the same X_g, in um over s), Table 6's layout (measured, 5-DOF model, 2-DOF
model and their relative errors, max and avg per configuration), and the printed Table 6 beside
them when the rig is the paper's machine."""

from __future__ import annotations

from ddfs.jobs.kinds.sync_compare import MODELS, SyncCompareResult
from ddfs.pages.figures.spec import (MODEL_TITLE, Column, Link, Table, ViewJob, Views, axis, colour, figure, in_um,
                                     in_percent)
from ddfs.pages.theme import MODEL_MEANING
from ddfs.science import paper


def _where(ratio: float, x_g: float) -> str:
    return f"(l2 - l1)/L = {ratio:.3g} (X_g = {1e3 * x_g:.0f} mm)"


def table6(r: SyncCompareResult) -> Table:
    rows = []
    for row in sorted(r.rows, key=lambda x: (x.X_g, x.dataset_id, x.statistic != "max")):
        rows.append({"position": _where(row.l2_minus_l1_over_L, row.X_g), "dataset_id": row.dataset_id,
                     "controller": r.controller_by_dataset.get(str(row.dataset_id)), "statistic": row.statistic.capitalize(),
                     "measured_um": in_um(row.measured), "paper_um": in_um(row.paper), "paper_percent": in_percent(row.paper_error),
                     "two_dof_um": in_um(row.two_dof), "two_dof_percent": in_percent(row.two_dof_error)})
    controllers = ", ".join(sorted(set(r.controller_by_dataset.values())))
    return Table(id="table6", title=f"Synchronous error y2 - y1, Table 6's layout ({controllers})", rows=rows, columns=[
        Column(key="position", label="Position of the stage"), Column(key="dataset_id", label="Dataset"),
        Column(key="statistic", label="Statistic"),
        Column(key="measured_um", label="Experimental results", unit="um", digits=3),
        Column(key="paper_um", label="5-DOF DCG model", unit="um", digits=3),
        Column(key="paper_percent", label="Relative error", unit="%", digits=3),
        Column(key="two_dof_um", label="normal 2-DOF model", unit="um", digits=3),
        Column(key="two_dof_percent", label="Relative error", unit="%", digits=3)],
        note="Relative error = |model - measured| / measured, as the paper prints it; Avg is the mean absolute value "
             "over the run.")


def paper_table6() -> Table:
    rows = [{**t, "proposed_percent": 100 * t["proposed_error"], "two_dof_percent": 100 * t["two_dof_error"],
             "statistic": t["statistic"].capitalize()} for t in paper.TABLE6]
    return Table(id="paper_table6", title="Table 6 as printed (the paper's bench)", rows=rows, columns=[
        Column(key="position", label="(l2 - l1) / L", unit=""), Column(key="statistic", label="Statistic"),
        Column(key="experiment_um", label="Experimental results", unit="um"), Column(key="proposed_um", label="Proposed DCG model", unit="um"),
        Column(key="proposed_percent", label="Relative error", unit="%", digits=3), Column(key="two_dof_um", label="Normal 2-DOF model", unit="um"),
        Column(key="two_dof_percent", label="Relative error", unit="%", digits=3)],
        note="Printed data, not computed here: shown beside this rig's results because it has the paper machine's geometry.")


def fig18(r: SyncCompareResult) -> list:
    """One figure per dataset: measured y2 - y1 and each model's simulation of the same run."""
    out = []
    where = {row.dataset_id: (row.l2_minus_l1_over_L, row.X_g) for row in r.rows}
    for ds_id in sorted(r.series, key=lambda k: (where.get(int(k), (0.0, 0.0))[1], int(k))):
        traces = []
        measured = r.measured.get(ds_id)
        if measured is not None:
            traces.append({"type": "scatter", "mode": "lines", "name": "measured", "x": measured.time, "y": in_um(measured.sync),
                           "line": {"color": colour("measured"), "width": 1.2}})
        for model in MODELS:
            s = r.series[ds_id].get(model)
            if s is not None:
                traces.append({"type": "scatter", "mode": "lines", "name": f"{MODEL_TITLE[model]} simulated", "x": s.time,
                               "y": in_um(s.sync), "line": {"color": colour(MODEL_MEANING[model]), "width": 1.2}})
        ratio, x_g = where.get(int(ds_id), (None, None))
        at = "" if ratio is None else f" at {_where(ratio, x_g)}"
        out.append(figure(f"fig18_{ds_id}", f"Synchronous error y2 - y1{at}, dataset {ds_id} ({r.controller_by_dataset[ds_id]})",
                          traces, x=axis("time", "s"), y=axis("synchronous error y2 - y1", "um"), height=320,
                          note=None if measured is not None else "This result predates the measured trace: only the simulations are drawn."))
    return out


def build(job: ViewJob) -> Views:
    r: SyncCompareResult = job.result
    printed = job.rig is not None and paper.is_paper_machine(job.rig)
    links = [Link(href=f"/datasets/{ds_id}", text=f"sync_error dataset {ds_id}") for ds_id in sorted(r.series, key=int)]
    return Views(figures=fig18(r), tables=[table6(r)] + ([paper_table6()] if printed else []), links=links)
