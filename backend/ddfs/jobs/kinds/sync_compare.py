"""``sync_compare``: measured synchronous errors against the 5-DOF and the normal 2-DOF model (Table 6).

Each ``sync_error`` dataset is simulated at its own X_g (``meta.X_g``) on its own reference
(``y1_ref``, ``y2_ref``), under the controller its ``meta.controller`` names (or the job's), with
the plant as the paper's 5-DOF model and as the 2-DOF model of eq. 34-35; the measured error is
the dataset's y2 - y1.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from ddfs.ingest.validate import meta_number
from ddfs.jobs.context import JobContext, JobInputError, JobOutput
from ddfs.jobs.kinds import _simulation as sim
from ddfs.jobs.registry import JobKind, register
from ddfs.jobs.results import Result, ResultPart, unit
from ddfs.science.control.controllers import CONTROLLERS
from ddfs.science.control.studies import error_statistics, fixed_gains, relative_error, run_parallel

MODELS = ("paper", "two_dof")
#: Points per drawn trace (each model's and the measured one): Fig. 18's oscillation over a
#: period is a few hundred features, and three configurations x three traces stay far below
#: the 1 MB a view may send.
SERIES_POINTS = 600


class SyncCompareParams(sim.LoopParams):
    controller: sim.ControllerName | None = Field(
        None, description="Controller of the simulations; default: the one the dataset's meta.controller names, else pid "
                          "(the paper's parallel uncoupled control of Table 6).")

    @model_validator(mode="after")
    def _gains(self):
        if self.controller is not None:
            sim.check_gains(self.controller, self.gains)
        return self


class SyncRow(ResultPart):
    """One line of Table 6: a statistic of one configuration, measured and simulated by both models."""

    dataset_id: int
    X_g: float = Field(json_schema_extra=unit("m"))
    l2_minus_l1_over_L: float = Field(json_schema_extra=unit(""))
    statistic: str = Field(description="max or avg (mean absolute value)")
    measured: float = Field(json_schema_extra=unit("m"))
    paper: float = Field(description="Simulated with the 5-DOF model.", json_schema_extra=unit("m"))
    paper_error: float | None = Field(json_schema_extra=unit(""))
    two_dof: float = Field(description="Simulated with the normal 2-DOF model.", json_schema_extra=unit("m"))
    two_dof_error: float | None = Field(json_schema_extra=unit(""))


class SyncCompareResult(Result):
    controller_by_dataset: dict[str, str]
    rows: list[SyncRow]
    series: dict[str, dict[str, sim.Series]] = Field(description="Per dataset id, per model.")
    measured: dict[str, sim.SyncTrace] = Field(default_factory=dict, description="Per dataset id: its y2 - y1 (Fig. 18's measured trace).")


def _controller(p: SyncCompareParams, meta: dict) -> str:
    if p.controller is not None:
        return p.controller
    named = str(meta.get("controller") or "").strip().lower()
    return named if named in CONTROLLERS else "pid"


def run(ctx: JobContext) -> JobOutput:
    p: SyncCompareParams = ctx.params
    sim.loop_ready()
    cases = []
    for ds in ctx.datasets:
        missing = [c for c in ("time", "y1_ref", "y1", "y2_ref", "y2") if c not in ds.measurement]
        if missing:
            raise JobInputError(f"dataset {ds.id} ({ds.name}) has no {', '.join(missing)} channel(s); sync_compare needs "
                                "time, y1_ref, y1, y2_ref, y2")
        x_g = meta_number(ds.meta, "X_g")
        if x_g is None:
            raise JobInputError(f"dataset {ds.id} ({ds.name}) has no finite numeric meta.X_g: the configuration to simulate")
        traj = sim.recorded_reference(ds, p.dt_s)
        plant_rig, design_rig = sim.rigs(ctx.rig, p, X_g=x_g)
        controller = _controller(p, ds.meta)
        # the same gains at every X_g, as the bench's controller keeps them (set at the design point)
        with sim.science_errors():
            gains = fixed_gains(controller, ctx.rig.with_changes(**(p.design or {})),
                                p.gains if p.controller is not None else None)
        for model in MODELS:
            cases.append((ds, x_g, controller, model,
                          lambda pr=plant_rig, dr=design_rig, c=controller, t=traj, g=gains, mo=model:
                          sim.simulate(pr, dr, p.model_copy(update={"model": mo}), c, t, g)))
    results = run_parallel([c[-1] for c in cases], progress=lambda d, n: ctx.progress(d / n, f"{d} of {n} simulations"))
    rows, series, used, traces = [], {}, {}, {}
    L = ctx.rig.L
    for k in range(0, len(cases), len(MODELS)):
        ds, x_g, controller, _, _ = cases[k]
        sims = dict(zip(MODELS, results[k:k + len(MODELS)]))
        sync = ds.measurement["y2"] - ds.measurement["y1"]
        measured = error_statistics(sync)
        traces[str(ds.id)] = sim.sync_trace(ds.measurement["time"], sync, SERIES_POINTS)
        simulated = {model: error_statistics(res.sync_error) for model, res in sims.items()}
        used[str(ds.id)] = controller
        series[str(ds.id)] = {model: sim.series(res, SERIES_POINTS) for model, res in sims.items()}
        for stat in ("max", "avg"):
            rows.append(SyncRow(dataset_id=ds.id, X_g=x_g, l2_minus_l1_over_L=2 * x_g / L, statistic=stat,
                                measured=measured[stat], paper=simulated["paper"][stat],
                                paper_error=relative_error(simulated["paper"][stat], measured[stat]),
                                two_dof=simulated["two_dof"][stat],
                                two_dof_error=relative_error(simulated["two_dof"][stat], measured[stat])))
    return JobOutput(result=SyncCompareResult(controller_by_dataset=used, rows=rows, series=series, measured=traces))


register(JobKind(
    name="sync_compare", title="Synchronous error: model vs measurement (Table 6)",
    description="Simulates each sync_error dataset at its X_g on its own reference with the 5-DOF and the normal 2-DOF "
                "model and reports Table 6's layout: measured, each model, relative error, for max and avg.",
    params=SyncCompareParams, result=SyncCompareResult, run=run, views=("sync_compare",), input_kinds=("sync_error",),
    needs_rig=True, min_datasets=1, measured_inputs=True,
    cost=lambda p, inputs: sim.reference_cost(p.dt_s, inputs, runs_per_dataset=len(MODELS), duration_s=None,
                                              parameters=("dt_s",)),
    cost_reads_inputs=True,
    prepare=sim.loop_ready,
))
