"""``controller_compare``: one trajectory under several controllers, in Table 7's layout."""

from __future__ import annotations

from pydantic import Field, model_validator

from ddfs.jobs.context import JobContext, JobOutput
from ddfs.jobs.kinds import _simulation as sim
from ddfs.jobs.registry import JobKind, register
from ddfs.jobs.results import Result, ResultPart, unit
from ddfs.science.control.studies import run_parallel


class ControllerCompareParams(sim.LoopParams):
    controllers: list[sim.ControllerName] = Field(["nccsmc", "ccsmc"], min_length=1, max_length=5,
                                                  description="Controllers to compare (default: Table 7's NCCSMC and CCSMC).")
    controller_gains: dict[sim.ControllerName, dict[str, float | str]] | None = Field(
        None, description="Gains per controller, replacing that controller's defaults.")
    trajectory: sim.TrajectoryParams = Field(default_factory=sim.SinusoidParams)
    duration_s: float | None = Field(None, gt=0, le=60.0, json_schema_extra=unit("s"))

    @model_validator(mode="after")
    def _check(self):
        if self.gains:
            raise ValueError("give gains per controller in controller_gains")
        if len(set(self.controllers)) != len(self.controllers):
            raise ValueError("each controller once")
        for name, g in (self.controller_gains or {}).items():
            sim.check_gains(name, g)
        return self


class ControllerRow(ResultPart):
    """Table 7's four numbers for one controller (tracking: the worse axis for max, the mean of both for avg)."""

    controller: str
    tracking_max: float = Field(json_schema_extra=unit("m"))
    sync_max: float = Field(json_schema_extra=unit("m"))
    tracking_avg: float = Field(json_schema_extra=unit("m"))
    sync_avg: float = Field(json_schema_extra=unit("m"))
    pitch_max: float = Field(json_schema_extra=unit("rad"))
    spectral_radius: float = Field(json_schema_extra=unit(""))
    gains: dict[str, float | str]


class ControllerCompareResult(Result):
    X_g: float = Field(json_schema_extra=unit("m"))
    Z_g: float = Field(json_schema_extra=unit("m"))
    trajectory: dict
    rows: list[ControllerRow]
    series: dict[str, sim.Series]


def run(ctx: JobContext) -> JobOutput:
    p: ControllerCompareParams = ctx.params
    plant_rig, design_rig = sim.rigs(ctx.rig, p)
    traj = sim.build_trajectory(p.trajectory, p.dt_s, p.duration_s)
    sim.loop_ready()
    gains = p.controller_gains or {}
    tasks = [lambda c=c: sim.simulate(plant_rig, design_rig, p, c, traj, gains.get(c)) for c in p.controllers]
    results = run_parallel(tasks, progress=lambda done, total: ctx.progress(done / total, f"{done} of {total} controllers"))
    rows, series = [], {}
    for name, res in zip(p.controllers, results):
        m = res.metrics()
        info = sim.run_info(res)
        rows.append(ControllerRow(controller=name, tracking_max=max(m["tracking_max_y1"], m["tracking_max_y2"]),
                                  sync_max=m["sync_max"], tracking_avg=(m["tracking_avg_y1"] + m["tracking_avg_y2"]) / 2,
                                  sync_avg=m["sync_avg"], pitch_max=m["pitch_max"], spectral_radius=info["spectral_radius"],
                                  gains=info["gains"]))
        series[name] = sim.series(res, sim.SERIES_POINTS // len(p.controllers))
    return JobOutput(result=ControllerCompareResult(X_g=plant_rig.X_g, Z_g=plant_rig.Z_g, trajectory=traj.description,
                                                    rows=rows, series=series))


register(JobKind(
    name="controller_compare", title="Controller comparison (Table 7)",
    description="The same trajectory under several controllers (default NCCSMC vs CCSMC): maximum and average tracking and "
                "synchronous errors, Table 7's layout, beside the paper's numbers.",
    params=ControllerCompareParams, result=ControllerCompareResult, run=run, views=("controller_compare",), needs_rig=True,
    cost=lambda p: sim.run_cost(p.dt_s, runs=len(p.controllers), trajectory=p.trajectory, duration_s=p.duration_s,
                                parameters=("controllers", "duration_s", "dt_s", "trajectory")),
    prepare=sim.loop_ready,
))
