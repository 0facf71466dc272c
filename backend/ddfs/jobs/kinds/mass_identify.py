"""``mass_identify``: equivalent mass per axis from constant-acceleration runs (eq. 21)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ddfs.jobs.context import JobContext, JobInputError, JobOutput
from ddfs.jobs.registry import JobKind, Params, register
from ddfs.jobs.results import Result, ResultPart, unit
from ddfs.science.identification.mass import identify_mass, implied_nut_masses


MAX_PLOT_POINTS = 2000  # per axis


class MassIdentifyParams(Params):
    friction: dict | None = Field(
        None, description="Friction per axis {y1: {F_C, F_S, v_s, delta, F_v}, y2: ...} (N, N, m/s, -, N s/m): "
        "a friction_fit job's result 'axes', or omitted to use the rig's friction.")
    fit_offset: bool = Field(False, description="Also fit a constant force offset per axis (N).")


class MassPoints(ResultPart):
    """The samples eq. 21 was fitted to (every n-th when there are more than MAX_PLOT_POINTS)."""

    acceleration: list[float] = Field(json_schema_extra=unit("m/s^2"))
    net_force: list[float] = Field(description="Drive force minus friction, F - F_fric(v).", json_schema_extra=unit("N"))


class AxisMassOut(ResultPart):
    """Eq. 21 on one axis."""

    mass: float = Field(json_schema_extra=unit("kg"))
    stderr: float | None = Field(json_schema_extra=unit("kg"))
    stderr_between_phases: float | None = Field(description="From the spread of the per-phase masses.", json_schema_extra=unit("kg"))
    ci95: tuple[float | None, float | None] = Field(json_schema_extra=unit("kg"))
    offset: float = Field(description="Fitted constant force offset (0 unless fit_offset).", json_schema_extra=unit("N"))
    rmse: float = Field(json_schema_extra=unit("N"))
    n_samples: int
    n_phases: int
    phase_masses: list[float] = Field(json_schema_extra=unit("kg"))
    points: MassPoints | None = Field(None, description="The samples fitted (absent in results stored before they were kept).")


class AxisMasses(ResultPart):
    """One mass per drive (None for an axis not identified)."""

    m_y1: float | None = Field(None, json_schema_extra=unit("kg"))
    m_y2: float | None = Field(None, json_schema_extra=unit("kg"))


class AxisMassIntervals(ResultPart):
    m_y1: tuple[float | None, float | None] | None = Field(None, json_schema_extra=unit("kg"))
    m_y2: tuple[float | None, float | None] | None = Field(None, json_schema_extra=unit("kg"))


class AxisCounts(ResultPart):
    y1: int | None = None
    y2: int | None = None


class AxisForces(ResultPart):
    y1: float | None = Field(None, json_schema_extra=unit("N"))
    y2: float | None = Field(None, json_schema_extra=unit("N"))


class MassIdentifyResult(Result):
    m_y1: float | None = Field(json_schema_extra=unit("kg"))
    m_y2: float | None = Field(json_schema_extra=unit("kg"))
    stderr: AxisMasses
    ci95: AxisMassIntervals
    n_samples: AxisCounts
    rmse: AxisForces
    axes: dict[Literal["y1", "y2"], AxisMassOut]
    warnings: list[str]
    implied_nut_mass: AxisMasses | None = Field(None, description="Identified mass minus the reflected drive mass and the stage share (the rig's m_y1, m_y2 of eq. 14).")
    stage_share: AxisMasses | None = Field(None, description="Share of the stage mass each drive carries at the test's X_g, m_s l2 / L and m_s l1 / L.")
    reflected_drive_mass: AxisMasses | None = Field(None, description="The rig's reflected drive mass per axis, J (2 pi / lead)^2 (0 in the nut-only reading).")
    X_g: float | None = Field(None, description="Centre-of-gravity offset the stage share was taken at.", json_schema_extra=unit("m"))
    X_g_source: Literal["datasets", "rig"] | None = Field(None, description="Where X_g came from: the accel_run datasets' meta, or the rig when they carry none.")


def run(ctx: JobContext) -> JobOutput:
    p: MassIdentifyParams = ctx.params
    friction = p.friction
    if friction is None and ctx.rig is not None and ctx.rig.friction:
        friction = {axis: fp.to_dict() for axis, fp in ctx.rig.friction.items()}
    if not friction:
        raise JobInputError("no friction known: give params.friction (e.g. a friction_fit result's 'axes') or a rig with friction parameters")
    friction = friction.get("axes", friction)
    cols = {k: [] for k in ("time", "axis", "acceleration", "velocity", "force")}
    offset = 0.0
    for ds in ctx.datasets:
        m = ds.measurement
        missing = [k for k in cols if k not in m]
        if missing:
            raise JobInputError(f"dataset {ds.id} has no {', '.join(missing)} channel(s); an accel_run needs {', '.join(cols)}")
        for k in cols:
            values = m[k]
            # Records are stacked in time; keep the time axis increasing across them.
            cols[k].append(values + offset if k == "time" else values)
        offset = cols["time"][-1][-1] + 1.0
    arrays = {k: np.concatenate(v) for k, v in cols.items()}
    present = [name for code, name in ((1.0, "y1"), (2.0, "y2")) if np.any(arrays["axis"] == code)]
    fit = identify_mass(arrays["time"], arrays["axis"], arrays["acceleration"], arrays["velocity"], arrays["force"],
                        friction=friction, axes=present, fit_offset=p.fit_offset)
    result = fit.to_dict()
    for name, axis_fit in fit.axes.items():
        step = max(1, axis_fit.acceleration.size // MAX_PLOT_POINTS)
        result["axes"][name]["points"] = {"acceleration": axis_fit.acceleration[::step].tolist(), "net_force": axis_fit.net_force[::step].tolist()}
    if ctx.rig is not None:
        # Eq. 21 identifies the mass each drive accelerates: the reflected drive mass, the
        # nut-side mass and the stage share at the X_g of the test (docs/paper-notes.md,
        # "Equivalent masses"); the rig's m_y1/m_y2 (eq. 14) are the nut-side masses alone.
        r = ctx.rig
        tested = {float(ds.meta["X_g"]) for ds in ctx.datasets if ds.meta.get("X_g") is not None}
        if len(tested) > 1:
            raise JobInputError(f"the accel_run datasets were taken at different X_g ({sorted(tested)} m); "
                                "identify each centre-of-gravity setting in its own job")
        x_g, source = (tested.pop(), "datasets") if tested else (r.X_g, "rig")
        share = r.stage_shares(x_g)
        reflected = {axis: r.reflected_mass(axis) for axis in ("y1", "y2")}
        result["implied_nut_mass"] = implied_nut_masses(result, stage_share=share, reflected=reflected)
        result["stage_share"] = {f"m_{axis}": v for axis, v in share.items()}
        result["reflected_drive_mass"] = {f"m_{axis}": v for axis, v in reflected.items()}
        result["X_g"], result["X_g_source"] = x_g, source
    return JobOutput(result=result, message=", ".join(present))


register(JobKind(
    name="mass_identify", title="Equivalent mass identification",
    description="m_y1, m_y2 (kg) by least squares over the constant-acceleration phases: force minus friction = m a (eq. 21).",
    params=MassIdentifyParams, result=MassIdentifyResult, run=run, views=("mass_identify",), input_kinds=("accel_run",), min_datasets=1,
))
