"""``pitch_study``: maximum pitch error over an X_g x Z_g grid (Table 5), beside measured pitch runs.

Every grid point is one trapezoidal move at the given speed and acceleration (Table 5: 100 mm/s,
1 m/s^2); the simulations run in parallel over the available cores. ``pitch_error`` datasets
add their configuration (``meta.X_g``, ``meta.Z_g``) to the grid and their max |theta_gx| as
the measurement.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from ddfs.jobs.context import JobContext, JobInputError, JobOutput
from ddfs.jobs.kinds import _simulation as sim
from ddfs.jobs.registry import JobKind, register
from ddfs.jobs.results import Result, ResultPart, unit
from ddfs.science.control.studies import pitch_grid, table5_rows


class PitchStudyParams(sim.LoopParams):
    controller: sim.ControllerName = Field("pid", description="Controller of every run (default: the parallel uncoupled P-PI).")
    X_g_values: list[float] | None = Field(None, min_length=1, max_length=20,
                                           description="Default: (l2 - l1) / L = 0, 0.25, 1 as in Table 5, i.e. X_g = 0, L/8, L/2.",
                                           json_schema_extra=unit("m"))
    Z_g_values: list[float] = Field([0.0, 0.15, 0.3], min_length=1, max_length=20, json_schema_extra=unit("m"))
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
    row: str = Field(description="'point', or one of the two maximum-variation rows")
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


def run(ctx: JobContext) -> JobOutput:
    p: PitchStudyParams = ctx.params
    if ctx.rig is None:
        raise JobInputError("a pitch study needs a rig (rig_id)")
    xs = list(p.X_g_values) if p.X_g_values is not None else [0.0, ctx.rig.L / 8, ctx.rig.L / 2]
    zs = list(p.Z_g_values)
    measured, points = {}, []
    for ds in ctx.datasets:
        if "theta_gx" not in ds.measurement:
            raise JobInputError(f"dataset {ds.id} ({ds.name}) has no theta_gx channel")
        x, z = ds.meta.get("X_g"), ds.meta.get("Z_g")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (x, z)):
            raise JobInputError(f"dataset {ds.id} ({ds.name}) needs numeric meta.X_g and meta.Z_g")
        x, z = float(x), float(z)
        xs += [x] if not np.any(np.isclose(xs, x, rtol=0, atol=1e-9)) else []
        zs += [z] if not np.any(np.isclose(zs, z, rtol=0, atol=1e-9)) else []
        key = (min(xs, key=lambda v: abs(v - x)), min(zs, key=lambda v: abs(v - z)))
        peak = float(np.max(np.abs(ds.measurement["theta_gx"])))
        measured[key] = max(measured.get(key, 0.0), peak)
        points.append(PitchMeasurement(dataset_id=ds.id, name=ds.name, X_g=x, Z_g=z, l2_minus_l1_over_L=2 * x / ctx.rig.L, measured=peak))
    xs, zs = sorted(xs), sorted(zs)
    sim.loop_ready()
    with sim.science_errors():
        grid = pitch_grid(ctx.rig, xs, zs, speed=p.speed, acceleration=p.acceleration, distance_m=p.distance_m,
                          duration_s=p.duration_s, controller=p.controller, gains=p.gains,
                          plant_changes=p.plant, design_changes=p.design, model=p.model, dt=p.dt_s,
                          errors=p.error_sources.sources(),
                          plant_options=p.plant_options(), seed=p.noise.seed,
                          progress=lambda d, n: ctx.progress(d / n, f"{d} of {n} configurations"))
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
    runs = _grid_size(p.X_g_values, 3, [d.x_g for d in inputs]) * _grid_size(p.Z_g_values, len(p.Z_g_values),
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
    prepare=sim.loop_ready,
))
