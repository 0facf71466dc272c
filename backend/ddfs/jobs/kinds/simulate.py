"""``simulate``: one closed-loop run of the stage (section 4): tracking, synchronous and pitch errors.

The reference is the trajectory parameter, or the ``y1_ref``, ``y2_ref`` of one ``sync_error``
dataset given as input (then X_g defaults to the dataset's ``meta.X_g``). The run is stored as
a ``sync_error`` dataset (grating scales y1, y2 against their references, plus theta_gx,
theta_gz, the stage y, currents and forces) with the job (and the input dataset) as its lineage.
"""

from __future__ import annotations

from pydantic import Field

from ddfs.ingest.validate import meta_number
from ddfs.jobs.context import JobContext, JobInputError, JobOutput, NewDataset
from ddfs.jobs.kinds import _simulation as sim
from ddfs.jobs.registry import JobKind, register
from ddfs.jobs.results import Result, unit
from ddfs.jobs.units import UM
from ddfs.science.measurement import Measurement

UNITS = {"time": "s", "y1_ref": "m", "y1": "m", "y2_ref": "m", "y2": "m", "theta_gx": "rad", "theta_gz": "rad", "y": "m",
         "current_y1": "A", "current_y2": "A", "force_y1": "N", "force_y2": "N"}


class SimulateParams(sim.RunParams):
    pass  # one run: RunParams's fields (a docstring here would become the schema's description)


class SimulateResult(Result):
    controller: str
    model: str
    gains: dict[str, float | str]
    X_g: float = Field(json_schema_extra=unit("m"))
    Z_g: float = Field(json_schema_extra=unit("m"))
    plant_overrides: dict[str, float]
    design_overrides: dict[str, float]
    duration_s: float = Field(json_schema_extra=unit("s"))
    dt_s: float = Field(json_schema_extra=unit("s"))
    spectral_radius: float = Field(description="Of the linearised closed loop (< 1: stable).", json_schema_extra=unit(""))
    friction_v_eps: float | None = Field(description="Width of the tanh regularisation of sign(v).", json_schema_extra=unit("m/s"))
    metrics: sim.Metrics
    series: sim.Series


def run(ctx: JobContext) -> JobOutput:
    p: SimulateParams = ctx.params
    x_g = None
    if ctx.datasets:  # the reference of a recorded run
        ds = ctx.datasets[0]
        missing = [c for c in sim.REFERENCE_CHANNELS if c not in ds.measurement]
        if missing:
            raise JobInputError(f"dataset {ds.id} ({ds.name}) has no {', '.join(missing)} channel(s) for a reference")
        traj = sim.recorded_reference(ds, p.dt_s)
        if p.duration_s is not None:
            traj = traj.truncated(int(round(p.duration_s / p.dt_s)))
        x_g = meta_number(ds.meta, "X_g") if p.X_g is None else None
    else:
        traj = sim.build_trajectory(p.trajectory, p.dt_s, p.duration_s)
    plant_rig, design_rig = sim.rigs(ctx.rig, p, X_g=x_g)
    sim.loop_ready()
    ctx.progress(0.1, f"{p.controller}: {traj.n_steps} control periods")
    res = sim.simulate(plant_rig, design_rig, p, p.controller, traj, p.gains)
    info = sim.run_info(res)
    result = SimulateResult(controller=p.controller, model=p.model, gains=info["gains"], X_g=plant_rig.X_g, Z_g=plant_rig.Z_g,
                            plant_overrides=p.plant or {}, design_overrides=p.design or {},
                            duration_s=traj.n_steps * traj.dt, dt_s=traj.dt, spectral_radius=info["spectral_radius"],
                            friction_v_eps=info["friction_v_eps"], metrics=sim.Metrics(**res.metrics()), series=sim.series(res))
    meta = {"X_g": plant_rig.X_g, "Z_g": plant_rig.Z_g, "controller": p.controller, "synthetic": True,
            "simulation": {"job_id": ctx.job_id, "model": p.model, "gains": info["gains"], "trajectory": traj.description}}
    m = Measurement.from_arrays(res.channels(), units=UNITS, sample_rate=1.0 / traj.dt)
    out = NewDataset(kind="sync_error", name=f"simulated {p.controller} X_g={plant_rig.X_g:g} Z_g={plant_rig.Z_g:g}",
                     measurement=m, meta=meta, source_ids=tuple(d.id for d in ctx.datasets), tags=("simulated",),
                     filename=f"simulate-job-{ctx.job_id}.csv")
    return JobOutput(result=result, datasets=(out,), message=f"sync max {UM(res.metrics()['sync_max']):.2f} {UM.unit}")


register(JobKind(
    name="simulate", title="Closed-loop simulation",
    description="One run of the stage under a controller (eq. 16, 20-35): tracking, synchronous (y2 - y1) and pitch errors, "
                "stored as a sync_error dataset. Gains: " + sim.gain_help(),
    params=SimulateParams, result=SimulateResult, run=run, views=("simulate",), needs_rig=True,
    input_kinds=("sync_error",), min_datasets=0, max_datasets=1,
    cost=lambda p, inputs: (
        sim.reference_cost(p.dt_s, inputs, runs_per_dataset=1, duration_s=p.duration_s, parameters=("duration_s", "dt_s"))
        if inputs else sim.run_cost(p.dt_s, runs=1, trajectory=p.trajectory, duration_s=p.duration_s,
                                    parameters=("duration_s", "dt_s", "trajectory"))),
    cost_reads_inputs=True,
    prepare=sim.loop_ready,
))
