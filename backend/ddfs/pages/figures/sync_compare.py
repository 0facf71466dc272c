"""``sync_compare`` view: Table 6's layout (measured, 5-DOF model, 2-DOF model, relative errors),
the printed Table 6 beside it, and the simulated synchronous errors of each configuration."""

from __future__ import annotations

from ddfs.jobs.kinds._simulation import Series
from ddfs.jobs.kinds.sync_compare import SyncCompareResult, SyncRow
from ddfs.pages.figures.spec import Column, Table, ViewJob, Views, axis, colour, column, figure
from ddfs.science import paper
from ddfs.pages.theme import MODEL_MEANING


def build(job: ViewJob) -> Views:
    r: SyncCompareResult = job.result
    table = Table(id="table6", title="Synchronous error, Table 6's layout", rows=[row.model_dump() for row in r.rows], columns=[
        column("dataset_id", "Dataset"), column("l2_minus_l1_over_L", "(l2 - l1) / L", model=SyncRow, digits=3),
        column("statistic", "Statistic"), column("measured", "Measured", model=SyncRow, digits=4),
        column("paper", "5-DOF model", model=SyncRow, digits=4), column("paper_error", "Rel. error", model=SyncRow, digits=3),
        column("two_dof", "2-DOF model", model=SyncRow, digits=4), column("two_dof_error", "Rel. error", model=SyncRow, digits=3)],
        note="Relative error = |model - measured| / measured, as the paper prints it; avg is the mean absolute value.")
    printed = Table(id="paper_table6", title="Table 6 as printed", rows=[dict(t) for t in paper.TABLE6], columns=[
        Column(key="position", label="(l2 - l1) / L", unit=""), Column(key="statistic", label="Statistic"),
        Column(key="experiment_um", label="Experiment", unit="um"), Column(key="proposed_um", label="DCG model", unit="um"),
        Column(key="proposed_error", label="Rel. error", unit=""), Column(key="two_dof_um", label="2-DOF model", unit="um"),
        Column(key="two_dof_error", label="Rel. error", unit="")])
    figures = []
    for ds_id, by_model in r.series.items():
        traces = [{"type": "scatter", "mode": "lines", "name": f"{model} model", "x": s.time, "y": s.sync,
                   "line": {"color": colour(MODEL_MEANING.get(model, "model")), "width": 1.2}} for model, s in by_model.items()]
        figures.append(figure(f"sync_{ds_id}", f"Simulated y2 - y1, dataset {ds_id} ({r.controller_by_dataset[ds_id]})", traces,
                              x=axis("time", model=Series), y=axis("y2 - y1", model=Series, field="sync"), height=320))
    return Views(figures=figures, tables=[table, printed])
