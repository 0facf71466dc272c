"""``pitch_study``: maximum pitch error over an X_g x Z_g grid (Table 5), beside measured pitch runs.

Every grid point is one trapezoidal move at the given speed and acceleration (Table 5: 100 mm/s,
1 m/s^2); the simulations run in parallel over the available cores, or on PostgreSQL in
batches of grid points over the workers (:mod:`ddfs.jobs.fanout`). ``pitch_error`` datasets
add their configuration (``meta.X_g``, ``meta.Z_g``) to the grid and their max |theta_gx| as
the measurement.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from ddfs.ingest.validate import meta_number
from ddfs.jobs.context import JobContext, JobInputError, JobOutput
from ddfs.jobs.kinds import _simulation as sim
from ddfs.jobs.registry import JobKind, register
from ddfs.jobs.results import Result, ResultPart, unit
from ddfs.science.control.studies import TABLE5_X_G_OVER_L, PitchGridRuns, run_parallel, table5_rows
from ddfs.science.rig import PAPER_Z_G


class PitchStudyParams(sim.LoopParams):
    controller: sim.ControllerName = Field("pid", description="Controller of every run (default: the parallel uncoupled P-PI).")
    X_g_values: list[float] | None = Field(None, min_length=1, max_length=20,
                                           description="Default: (l2 - l1) / L = 0, 0.25, 1 as in Table 5, i.e. X_g = 0, L/8, L/2.",
                                           json_schema_extra=unit("m"))
    Z_g_values: list[float] = Field(list(PAPER_Z_G), min_length=1, max_length=20, json_schema_extra=unit("m"))
    speed: float = Field(0.1, gt=0, le=5.0, json_schema_extra=unit("m/s"))
    acceleration: float = Field(1.0, gt=0, le=50.0, json_schema_extra=unit("m/s^2"))
    distance_m: float = Field(0.2, gt=0, le=2.0, json_schema_extra=unit("m"))
    duration_s: float | None = Field(None, gt=0, le=30.0, description="Default: the whole move.", json_schema_extra=unit("s"))

    @model_validator(mode="after")
    def _gains(self):
        sim.check_gains(self.controller, self.gains)
        if self.X_g is not None or self.Z_g is not None:
            raise ValueError("a pitch study sets X_g and Z_g by its grid: use X_g_values and Z_g_values")
        return self


class Table5Row(ResultPart):
    row: str = Field(description="'point', or one of the two maximum-variation rows: the largest max - min over X_g at any "
                                 "Z_g, and over Z_g at any X_g (not the paper's printed x row, row L minus row 0 at Z_g = 0)")
    l2_minus_l1_over_L: float | None = Field(json_schema_extra=unit(""))
    X_g: float | None = Field(json_schema_extra=unit("m"))
    Z_g: float | None = Field(json_schema_extra=unit("m"))
    simulated: float | None = Field(json_schema_extra=unit("rad"))
    measured: float | None = Field(json_schema_extra=unit("rad"))
    relative_error: float | None = Field(json_schema_extra=unit(""))


class PitchMeasurement(ResultPart):
    """One pitch_error dataset: its configuration and its max |theta_gx| (Table 5's "experiment")."""

    dataset_id: int
    name: str
    X_g: float = Field(json_schema_extra=unit("m"))
    Z_g: float = Field(json_schema_extra=unit("m"))
    l2_minus_l1_over_L: float = Field(json_schema_extra=unit(""))
    measured: float = Field(description="max |theta_gx| of the run", json_schema_extra=unit("rad"))


class PitchStudyResult(Result):
    controller: str
    X_g: list[float] = Field(json_schema_extra=unit("m"))
    Z_g: list[float] = Field(json_schema_extra=unit("m"))
    pitch_max: list[list[float]] = Field(description="[X_g index][Z_g index]", json_schema_extra=unit("rad"))
    sync_max: list[list[float]] = Field(description="[X_g index][Z_g index]", json_schema_extra=unit("m"))
    rows: list[Table5Row]
    measured_points: list[PitchMeasurement] = Field(default_factory=list, description="Each pitch_error dataset on its own (Fig. 16's markers).")
    speed: float = Field(json_schema_extra=unit("m/s"))
    acceleration: float = Field(json_schema_extra=unit("m/s^2"))


def _grid(ctx: JobContext) -> tuple[PitchGridRuns, dict, list[PitchMeasurement]]:
    """The job's grid runs (its X_g and Z_g values and each pitch_error dataset's), the measured
    maximum at each point and each dataset's measurement: the job's run builds them, and so does
    a worker that runs some of its points (:class:`PitchStudy`)."""
    p: PitchStudyParams = ctx.params
    if ctx.rig is None:
        raise JobInputError("a pitch study needs a rig (rig_id)")
    xs = list(p.X_g_values) if p.X_g_values is not None else [share * ctx.rig.L for share in TABLE5_X_G_OVER_L]
    zs = list(p.Z_g_values)
    measured, points = {}, []
    for ds in ctx.datasets:
        if "theta_gx" not in ds.measurement:
            raise JobInputError(f"dataset {ds.id} ({ds.name}) has no theta_gx channel")
        x, z = meta_number(ds.meta, "X_g"), meta_number(ds.meta, "Z_g")
        if x is None or z is None:
            raise JobInputError(f"dataset {ds.id} ({ds.name}) needs finite numeric meta.X_g and meta.Z_g")
        xs += [x] if not np.any(np.isclose(xs, x, rtol=0, atol=1e-9)) else []
        zs += [z] if not np.any(np.isclose(zs, z, rtol=0, atol=1e-9)) else []
        key = (min(xs, key=lambda v: abs(v - x)), min(zs, key=lambda v: abs(v - z)))
        peak = float(np.max(np.abs(ds.measurement["theta_gx"])))
        measured[key] = max(measured.get(key, 0.0), peak)
        points.append(PitchMeasurement(dataset_id=ds.id, name=ds.name, X_g=x, Z_g=z, l2_minus_l1_over_L=2 * x / ctx.rig.L, measured=peak))
    sim.loop_ready()
    with sim.science_errors():
        runs = PitchGridRuns(ctx.rig, sorted(xs), sorted(zs), speed=p.speed, acceleration=p.acceleration, distance_m=p.distance_m,
                             duration_s=p.duration_s, controller=p.controller, gains=p.gains, plant_changes=p.plant,
                             design_changes=p.design, model=p.model, dt=p.dt_s, errors=p.error_sources.sources(),
                             plant_options=p.plant_options(), seed=p.noise.seed)
    return runs, measured, points


class PitchStudy:
    """A pitch study's runs by grid point, for :mod:`ddfs.jobs.fanout`: an item is a point's
    index, its result [pitch_max, sync_max]."""

    def __init__(self, runs: PitchGridRuns):
        self.runs = runs

    def run_items(self, items: list, *, workers: int | None, check) -> list:
        with sim.science_errors():
            out = run_parallel([lambda i=i: self.runs.run(i) for i in items], workers=workers, progress=lambda done, total: check())
        return [[float(pitch), float(sync)] for pitch, sync in out]


def _study(ctx: JobContext) -> PitchStudy:
    return PitchStudy(_grid(ctx)[0])


def run(ctx: JobContext) -> JobOutput:
    p: PitchStudyParams = ctx.params
    runs, measured, points = _grid(ctx)
    n = len(runs.points)
    if ctx.fanout is not None:  # over the workers (the distributed engine)
        results = ctx.fanout.map(PitchStudy(runs), list(range(n)), periods_per_item=runs.trajectory.n_steps,
                                 progress=lambda d, k: ctx.progress(d / k, f"{d} of {k} batches of configurations"))
    else:
        with sim.science_errors():
            results = run_parallel([lambda i=i: runs.run(i) for i in range(n)],
                                   progress=lambda d, k: ctx.progress(d / k, f"{d} of {k} configurations"))
    grid = runs.grid(results)
    xs, zs = grid.X_g.tolist(), grid.Z_g.tolist()
    rows = [Table5Row(**r) for r in table5_rows(grid, ctx.rig.L, measured)]
    return JobOutput(result=PitchStudyResult(controller=p.controller, X_g=xs, Z_g=zs, pitch_max=grid.pitch_max.tolist(),
                                             sync_max=grid.sync_max.tolist(), rows=rows, measured_points=points, speed=p.speed,
                                             acceleration=p.acceleration))


def _grid_size(given: list[float] | None, default_points: int, added: list[float | None]) -> int:
    """Points on one axis of the grid: the given values (or the default's count) and each
    dataset's value not on them (:func:`run` merges values 1e-9 apart; a default's points
    depend on the rig, so a dataset's value counts as new unless it is 0 or given)."""
    points = list(given) if given is not None else [0.0]
    extra = default_points - len(points) if given is None else 0
    for v in added:
        if v is not None and not np.any(np.isclose(points, v, rtol=0, atol=1e-9)):
            points.append(v)
    return len(points) + extra


def _cost(p: PitchStudyParams, inputs):
    """Every grid point is a run of the move (the default X_g grid has Table 5's three points,
    and each pitch_error dataset adds its X_g and Z_g when they are not on it)."""
    move = sim.MoveParams(distance_m=p.distance_m, v_max=p.speed, a_max=p.acceleration)
    runs = _grid_size(p.X_g_values, len(TABLE5_X_G_OVER_L), [d.x_g for d in inputs]) * _grid_size(p.Z_g_values, len(p.Z_g_values),
                                                                          [d.z_g for d in inputs])
    return sim.run_cost(p.dt_s, runs=runs, trajectory=move, duration_s=p.duration_s,
                        parameters=("X_g_values", "Z_g_values", "duration_s", "dt_s", "distance_m", "speed")
                        + (("dataset_ids",) if inputs else ()))


register(JobKind(
    name="pitch_study", title="Pitch error over X_g and Z_g (Table 5)",
    description="Maximum pitch error theta_gx of a trapezoidal move at every X_g x Z_g grid point (parallel over the cores), "
                "beside measured pitch_error datasets, in Table 5's layout with its two maximum-variation rows.",
    params=PitchStudyParams, result=PitchStudyResult, run=run, views=("pitch_study",), input_kinds=("pitch_error",),
    needs_rig=True, min_datasets=0, measured_inputs=True, cost=_cost, cost_reads_inputs=True,
    prepare=sim.loop_ready, study=_study,
))
