"""``friction_fit``: Stribeck + Coulomb + viscous friction per axis (eq. 20) from steady-state
points or raw constant-velocity runs, with standard errors and identifiability warnings."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ddfs.jobs.context import JobContext, JobInputError, JobOutput
from ddfs.jobs.registry import JobKind, Params, register
from ddfs.jobs.results import Result, ResultPart, unit
from ddfs.science.identification.friction import extract_plateaus, fit_friction_axes, velocity_from_position

MAX_PLOT_POINTS = 5000
MIN_AUTO_PLATEAUS = 5


class FrictionFitParams(Params):
    delta: float | Literal["free"] = Field(2.0, description="Stribeck exponent: a number fixes it (paper: 2), 'free' fits it.")
    asymmetric: bool = Field(False, description="Separate parameters for positive and negative velocity.")
    loss: Literal["linear", "soft_l1", "huber", "cauchy"] = Field("soft_l1", description="Robust loss of the least-squares fit.")
    invert_force: bool = Field(False, description="The file logs friction with the opposite sign to the motion.")
    noise: Literal["additive", "proportional"] = Field(
        "additive", description="Force noise model: the same spread at every speed, or proportional to the force "
        "(then points are weighted by 1/|F|). The 95 % intervals are honest when it matches the data.")
    raw_runs: Literal["auto", "plateaus", "samples"] = Field(
        "auto", description="Runs with a time column: fit plateau means (constant-velocity runs), every sample (sweeps), "
        "or auto: plateaus where at least 5 are found, else samples.")
    plateau_rel_tolerance: float = Field(0.05, gt=0, lt=1, description="Raw runs: relative velocity spread accepted within a plateau.")
    plateau_force_rel_tolerance: float = Field(0.02, gt=0, lt=1, description="Raw runs: relative force drift accepted once settled.")
    plateau_min_samples: int = Field(20, ge=3, description="Raw runs: fewest samples in a plateau.")


class StribeckValues(ResultPart):
    """One number per eq. 20 parameter (a standard error; None when fixed or undetermined)."""

    F_C: float | None = Field(None, json_schema_extra=unit("N"))
    F_S: float | None = Field(None, json_schema_extra=unit("N"))
    v_s: float | None = Field(None, json_schema_extra=unit("m/s"))
    delta: float | None = Field(None, json_schema_extra=unit(""))
    F_v: float | None = Field(None, json_schema_extra=unit("N s/m"))


class StribeckIntervals(ResultPart):
    """95 % interval (low, high) per eq. 20 parameter; None when fixed or undetermined."""

    F_C: tuple[float, float] | None = Field(None, json_schema_extra=unit("N"))
    F_S: tuple[float, float] | None = Field(None, json_schema_extra=unit("N"))
    v_s: tuple[float, float] | None = Field(None, json_schema_extra=unit("m/s"))
    delta: tuple[float, float] | None = Field(None, json_schema_extra=unit(""))
    F_v: tuple[float, float] | None = Field(None, json_schema_extra=unit("N s/m"))


class FrictionSide(ResultPart):
    """Eq. 20 fitted to one velocity sign (or both, for a symmetric fit)."""

    F_C: float = Field(description="Coulomb force.", json_schema_extra=unit("N"))
    F_S: float = Field(description="Static (breakaway) force.", json_schema_extra=unit("N"))
    v_s: float = Field(description="Stribeck velocity.", json_schema_extra=unit("m/s"))
    delta: float = Field(description="Stribeck exponent.", json_schema_extra=unit(""))
    F_v: float = Field(description="Viscous coefficient.", json_schema_extra=unit("N s/m"))
    rmse: float = Field(description="Root-mean-square residual of the force.", json_schema_extra=unit("N"))
    stderr: StribeckValues
    ci95: StribeckIntervals
    n_points: int
    speed_range: tuple[float, float] = Field(description="Smallest and largest |v| fitted.", json_schema_extra=unit("m/s"))
    direction: Literal["both", "positive", "negative"]
    loss: str
    fixed: list[str] = Field(description="Parameters held at their given value.")
    warnings: list[str]


class FrictionAxis(FrictionSide):
    """One axis: the top-level values are the positive-velocity (or the symmetric) set;
    ``negative`` is the negative-velocity set of an asymmetric fit (magnitudes, against the motion)."""

    asymmetric: bool
    negative: FrictionSide | None = None


class FrictionPoints(ResultPart):
    """The (velocity, force) points the fit used, after invert_force and plateau extraction
    (every n-th when there are more than MAX_PLOT_POINTS)."""

    axis: list[float] = Field(description="1.0 for y1, 2.0 for y2.")
    velocity: list[float] = Field(json_schema_extra=unit("m/s"))
    force: list[float] = Field(json_schema_extra=unit("N"))


class FrictionFitResult(Result):
    axes: dict[Literal["y1", "y2"], FrictionAxis]
    points: FrictionPoints
    notes: list[str]


def _points(ctx: JobContext, p: FrictionFitParams):
    axes, vs, fs, notes = [], [], [], []
    for ds in ctx.datasets:
        m = ds.measurement
        force = m["force"] * (-1.0 if p.invert_force else 1.0)
        axis = m["axis"] if "axis" in m else None
        if axis is None:
            raise JobInputError(f"dataset {ds.id} has no axis channel (or meta.axis)")
        if "time" not in m:  # steady-state points
            axes.append(axis), vs.append(m["velocity"]), fs.append(force)
            continue
        t = m["time"]
        v = m["velocity"] if "velocity" in m else velocity_from_position(t, m["position"])
        if "velocity" not in m:
            notes.append(f"dataset {ds.id}: velocity derived from position (Savitzky-Golay)")
        for code in np.unique(axis):
            sel = axis == code
            n_plateaus = 0
            if p.raw_runs != "samples":
                pl = extract_plateaus(t[sel], v[sel], force[sel], rel_tolerance=p.plateau_rel_tolerance,
                                      force_rel_tolerance=p.plateau_force_rel_tolerance, min_samples=p.plateau_min_samples)
                n_plateaus = pl.velocity.size
            if p.raw_runs == "plateaus" and n_plateaus == 0:
                raise JobInputError(f"dataset {ds.id}: no constant-velocity plateau found on axis y{int(code)}; loosen plateau_rel_tolerance")
            if p.raw_runs == "plateaus" or (p.raw_runs == "auto" and n_plateaus >= MIN_AUTO_PLATEAUS):
                axes.append(np.full(n_plateaus, code)), vs.append(pl.velocity), fs.append(pl.force)
                notes.append(f"dataset {ds.id} axis y{int(code)}: {n_plateaus} plateaus from the raw run")
            else:
                axes.append(np.full(int(sel.sum()), code)), vs.append(v[sel]), fs.append(force[sel])
                notes.append(f"dataset {ds.id} axis y{int(code)}: every sample fitted ({n_plateaus} plateaus found; "
                             "dynamic effects at reversals stay in the residual)")
        ctx.progress(0.5 * len(vs) / max(1, len(ctx.datasets)), f"points of dataset {ds.id}")
    return np.concatenate(axes), np.concatenate(vs), np.concatenate(fs), notes


def run(ctx: JobContext) -> JobOutput:
    p: FrictionFitParams = ctx.params
    axis, v, f, notes = _points(ctx, p)
    present = [name for code, name in ((1.0, "y1"), (2.0, "y2")) if np.any(axis == code)]
    sigma = np.maximum(np.abs(f), 1e-12 * max(float(np.abs(f).max()), 1.0)) if p.noise == "proportional" else None
    fit = fit_friction_axes(axis, v, f, axes=present, delta=p.delta, asymmetric=p.asymmetric, loss=p.loss, sigma=sigma)
    result = fit.to_dict()
    step = max(1, v.size // MAX_PLOT_POINTS)
    result["points"] = {"axis": axis[::step].tolist(), "velocity": v[::step].tolist(), "force": f[::step].tolist()}
    result["notes"] = notes
    return JobOutput(result=result, message=", ".join(present) + " fitted")


register(JobKind(
    name="friction_fit", title="Friction identification",
    description="Eq. 20 per axis (F_C, F_S, v_s, delta, F_v) by robust bounded least squares, with standard errors and 95 % intervals.",
    params=FrictionFitParams, result=FrictionFitResult, run=run, views=("friction_fit",), input_kinds=("friction",), min_datasets=1,
))
