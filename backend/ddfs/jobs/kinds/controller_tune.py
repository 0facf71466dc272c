"""``controller_tune``: the gains of a controller tuned over an envelope of centre-of-gravity
configurations, on a design model built from the bench's identification, and checked against the
rig's measured ``sync_error`` runs where there are some.

Science: :mod:`ddfs.science.control.tuning` (differential evolution on metrics-only closed-loop
runs) and :mod:`ddfs.science.control.design_model` (the design rig from a rig revision, a
``friction_fit`` and a ``mass_identify`` result, with the provenance of every number).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, replace
from typing import Container, Literal, Mapping, Sequence

import numpy as np

from pydantic import Field, ValidationError, model_validator

from ddfs.ingest.validate import meta_number
from ddfs.jobs.context import JobContext, JobInputError, JobOutput
from ddfs.jobs.kinds import _simulation as sim
from ddfs.jobs.kinds.friction_fit import FrictionFitResult
from ddfs.jobs.kinds.mass_identify import MassIdentifyResult
from ddfs.jobs.registry import Cost, InputSize, JobKind, Params, register
from ddfs.jobs.results import Result, ResultPart, unit
from ddfs.science import control
from ddfs.science.control.controllers import CONTROLLERS
from ddfs.science.control.design_model import DesignModel, DesignModelError, design_model
from ddfs.science.control.simulation import METRICS_CHUNK
from ddfs.science.control.studies import available_cores, error_statistics, relative_error
from ddfs.science.control.trajectory import REFERENCE_ROWS, sinusoid_period_s
from ddfs.science.control.tuning import (COMMAND_RANGE_V, ConfigurationMetrics, Envelope, TuneError, TuneProblem, TuneResult,
                                         current_limit_of, evaluate, evaluation_budget, pareto_front, tune)
from ddfs.science.identification.mass import implied_nut_masses
from ddfs.science.rig import ENVELOPE_X_G_OVER_L, PAPER_Z_G, RigParameters, envelope_x_g, x_g_beyond_half_l

#: Evaluated gain sets drawn in the population cloud at most (every front point is kept).
MAX_POPULATION_POINTS = 3000


def _numeric_gains(controller: str) -> list[str]:
    return [g.name for g in CONTROLLERS[controller].gains]


class DesignModelParams(Params):
    """The controller's design model from the bench's identification (module docstring of
    :mod:`ddfs.science.control.design_model`)."""

    rig_revision: int | None = Field(None, ge=1, le=2**31 - 1, description="Revision of the job's rig the model starts "
                                     "from, e.g. the one a model_update was applied as (default: the revision the job runs on).")
    friction_fit_job_id: int | None = Field(None, ge=1, le=2**63 - 1, description="A succeeded friction_fit job: each axis's eq. 20 parameters.")
    mass_identify_job_id: int | None = Field(None, ge=1, le=2**63 - 1, description="A succeeded mass_identify job: the nut-side masses "
                                             "m_y1, m_y2 (eq. 21's masses less the stage share and the reflected drive mass).")
    plant: Literal["rig", "design_model"] = Field(
        "rig", description="What the gains are tuned against: the job's rig as it is (e.g. the nominal preset), or the "
        "identified design model itself.")


class ControllerTuneParams(sim.RunParams):
    X_g_values: list[float] | None = Field(None, min_length=1, max_length=10, description="The envelope's X_g (default 0, L/4, L/2).",
                                           json_schema_extra=unit("m"))
    Z_g_values: list[float] = Field(list(PAPER_Z_G), min_length=1, max_length=10, json_schema_extra=unit("m"))
    tuned_gains: list[str] | None = Field(None, min_length=1, max_length=6,
                                          description="Gains searched (default: every gain of the controller); the others stay "
                                                      "at their defaults or at params.gains.")
    bounds: dict[str, tuple[float, float]] | None = Field(
        None, description="Search range (low, high) per tuned gain, in the gain's unit; default: the default / 4 to x 4.")
    objective: Literal["sync_max", "tracking_max"] = Field(
        "sync_max", description="Minimised: the worst case over the envelope of the maximum synchronous error |y2 - y1|, or "
                                "of the worse axis's maximum tracking error.")
    tracking_limit_m: float | None = Field(None, gt=0, le=1.0, description="Largest tracking error allowed at any configuration "
                                           "(default: the default gains' worst case).", json_schema_extra=unit("m"))
    current_limit_a: float | None = Field(None, gt=0, le=1e4, description=f"Each drive's current limit; the plant clips at it "
                                          f"(default: Table 2's k_a times a {COMMAND_RANGE_V:g} V command).", json_schema_extra=unit("A"))
    min_decay_rate: float = Field(0.5, ge=0, le=1e4, description="Stability margin: the linearised loop's slowest mode must "
                                  "decay at least this fast, -ln(spectral radius) / dt.", json_schema_extra=unit("1/s"))
    sliding_limit: float = Field(1.0, gt=0, le=100.0, description="SMC: largest max |S| / phi allowed (1: the sliding "
                                 "variables stay inside the boundary layer of eq. 28).", json_schema_extra=unit(""))
    seed: int = Field(0, ge=0, le=2**32 - 1, description="Seed of differential evolution (the same seed, the same result).")
    popsize: int = Field(10, ge=2, le=50, description="Population per tuned gain.")
    maxiter: int = Field(20, ge=1, le=200, description="Most generations.")
    design_model: DesignModelParams | None = Field(None, description="Design the controller on the identified model "
                                                   "(default: on the job's rig).")
    plant_variants: int = Field(0, ge=0, le=8, description="Further plants in the envelope, drawn (seeded by seed) from the "
                                "design model's identified friction and nut masses with their standard errors (independent "
                                "normal draws: the fits keep no covariance); every configuration runs on each.")

    @model_validator(mode="after")
    def _check(self):  # after RunParams's check of the gains' names
        if self.X_g is not None or self.Z_g is not None:
            raise ValueError("a tuning sets X_g and Z_g by its envelope: use X_g_values and Z_g_values")
        names = _numeric_gains(self.controller)
        for name in self.tuned_gains or ():
            if name not in names:
                raise ValueError(f"tuned_gains: {name!r} is not a gain of {self.controller}; its gains are {names}")
        tuned = self.tuned_gains or names
        for name, (lo, hi) in (self.bounds or {}).items():
            if name not in tuned:
                raise ValueError(f"bounds: {name!r} is not a tuned gain ({tuned})")
            if not (0 < lo < hi and math.isfinite(hi)):
                raise ValueError(f"bounds of {name} must be 0 < low < high, got ({lo}, {hi})")
        for name in tuned:
            if isinstance((self.gains or {}).get(name), str):
                raise ValueError(f"gains: {name} is tuned and must be a number")
        return self

    @property
    def identification_job_ids(self) -> list[int]:
        """The friction_fit and mass_identify jobs the runner loads (``JobKind.job_inputs``)."""
        d = self.design_model
        return [] if d is None else [j for j in (d.friction_fit_job_id, d.mass_identify_job_id) if j is not None]

    @property
    def design_revisions(self) -> list[int]:
        """The rig revision the design model starts from (``JobKind.rig_revisions``)."""
        d = self.design_model
        return [] if d is None or d.rig_revision is None else [d.rig_revision]


class ModelValue(ResultPart):
    """One number of the design model and where it came from."""

    parameter: str
    value: float
    unit: str = Field(description="The value's SI unit ('' dimensionless).")
    source: str
    stderr: float | None = Field(None, description="Standard error, in the value's unit, where the source gives one.")


class DesignModelOut(ResultPart):
    plant: Literal["rig", "design_model"] = Field(description="What the gains were tuned against.")
    values: list[ModelValue]


class GainOut(ResultPart):
    name: str
    value: float | str = Field(description="The tuned value (in ``unit``), or the option's choice.")
    default: float | str
    unit: str
    tuned: bool
    lower: float | None = Field(None, description="Search range, low end (tuned gains).")
    upper: float | None = Field(None, description="Search range, high end (tuned gains).")
    description: str


class ConfigMetrics(ResultPart):
    """A configuration's run under one gain set; None: not simulated (unstable) or diverged."""

    sync_max: float | None = Field(json_schema_extra=unit("m"))
    tracking_max: float | None = Field(description="The worse axis.", json_schema_extra=unit("m"))
    current_peak: float | None = Field(description="Largest current either drive was asked for.", json_schema_extra=unit("A"))
    current_rms: float | None = Field(description="RMS of both drives' current commands.", json_schema_extra=unit("A"))
    sliding_ratio: float | None = Field(description="max |S| / phi (SMC with tanh; 0 otherwise).", json_schema_extra=unit(""))
    decay_rate: float | None = Field(description="-ln(spectral radius) / dt of the linearised loop.", json_schema_extra=unit("1/s"))
    ran: bool
    active: list[str] = Field(description="Constraints violated here: tracking, current, stability, sliding_layer.")
    violations: dict[str, float | None] = Field(description="Relative violation of each active constraint.")


class ConfigRow(ResultPart):
    X_g: float = Field(json_schema_extra=unit("m"))
    Z_g: float = Field(json_schema_extra=unit("m"))
    variant: int = Field(0, description="0: the plant; k > 0: the k-th plant variant (plant_variants).")
    default: ConfigMetrics
    tuned: ConfigMetrics


class Worst(ResultPart):
    """Worst cases over the envelope."""

    sync_max: float | None = Field(json_schema_extra=unit("m"))
    tracking_max: float | None = Field(json_schema_extra=unit("m"))
    current_peak: float | None = Field(json_schema_extra=unit("A"))
    current_rms: float | None = Field(json_schema_extra=unit("A"))
    feasible: bool


class PopulationPoint(ResultPart):
    """One evaluated gain set's worst cases (the Pareto figures' cloud)."""

    index: int = Field(description="Order of evaluation (0: the default gains).")
    sync_max: float | None = Field(json_schema_extra=unit("m"))
    tracking_max: float | None = Field(json_schema_extra=unit("m"))
    current_rms: float | None = Field(json_schema_extra=unit("A"))
    feasible: bool


class ParetoPoint(ResultPart):
    index: int
    sync_max: float = Field(json_schema_extra=unit("m"))
    other: float = Field(description="tracking_max (m) or current_rms (A), as the front says.")
    gains: dict[str, float]


class ParetoFront(ResultPart):
    against: Literal["tracking_max", "current_rms"]
    unit: str
    points: list[ParetoPoint] = Field(description="Feasible gain sets no other feasible set beats on both.")


class SensitivityRow(ResultPart):
    gain: str
    value: float = Field(description="The tuned value, in the gain's unit.")
    unit: str
    step: float = Field(description="Central-difference step in ln g.", json_schema_extra=unit(""))
    objective_minus: float | None = Field(description="Objective at g e^-step (None: infeasible).", json_schema_extra=unit("m"))
    objective_plus: float | None = Field(description="Objective at g e^+step.", json_schema_extra=unit("m"))
    derivative: float | None = Field(description="d objective / d ln g.", json_schema_extra=unit("m"))
    feasible: bool


class ExportRow(ResultPart):
    """One line of the gain export (docs/controller-tuning.md)."""

    parameter: str
    value: float | str
    unit: str
    group: Literal["gain", "option", "sampling", "limit", "design_model"]
    description: str


class GainExport(ResultPart):
    controller: str
    dt_s: float = Field(json_schema_extra=unit("s"))
    parameters: list[ExportRow]


class Constraints(ResultPart):
    tracking_limit_m: float = Field(json_schema_extra=unit("m"))
    current_limit_a: float = Field(json_schema_extra=unit("A"))
    min_decay_rate: float = Field(json_schema_extra=unit("1/s"))
    sliding_limit: float = Field(json_schema_extra=unit(""))


class Optimiser(ResultPart):
    method: str
    seed: int
    popsize: int
    maxiter: int
    generations: int
    gain_sets: int = Field(description="Gain sets evaluated (the default, the population, the sensitivity).")
    runs: int = Field(description="Closed-loop runs (gain sets x configurations).")
    converged: bool
    message: str


class MeasuredRow(ResultPart):
    """A measured ``sync_error`` run of the rig against the runs predicted at its configuration."""

    dataset_id: int
    name: str
    X_g: float = Field(json_schema_extra=unit("m"))
    Z_g: float = Field(json_schema_extra=unit("m"))
    Z_g_assumed: bool = Field(description="The dataset's meta gives no Z_g: the rig's is taken.")
    measured_controller: str | None = Field(description="The controller its meta.controller names (None: not said).")
    trajectory: str = Field(description="The reference the predictions ran.")
    trajectory_assumed: bool = Field(description="The dataset records no reference: the tuning's trajectory is assumed.")
    measured_sync_max: float = Field(description="max |y2 - y1| of the recorded scales.", json_schema_extra=unit("m"))
    default_sync_max: float | None = Field(description="Predicted with the default gains (None: unstable or diverged).",
                                           json_schema_extra=unit("m"))
    tuned_sync_max: float | None = Field(description="Predicted with the tuned gains.", json_schema_extra=unit("m"))
    default_error: float | None = Field(description="|predicted with the default gains - measured| / measured.",
                                        json_schema_extra=unit(""))


class MeasuredComparison(ResultPart):
    rows: list[MeasuredRow] = Field(description="One per measured sync_error dataset of the rig the job read.")
    skipped: list[str] = Field(description="Datasets read but not compared, and why.")
    note: str


class ControllerTuneResult(Result):
    controller: str
    objective: Literal["sync_max", "tracking_max"]
    model: str
    dt_s: float = Field(json_schema_extra=unit("s"))
    duration_s: float = Field(json_schema_extra=unit("s"))
    trajectory: dict
    gains: list[GainOut]
    tuned_gains: dict[str, float | str] = Field(description="The whole gain set to run with (simulate's params.gains).")
    default_gains: dict[str, float | str]
    improvement: float | None = Field(description="Default worst-case objective / tuned.", json_schema_extra=unit(""))
    default_worst: Worst
    tuned_worst: Worst
    configurations: list[ConfigRow]
    constraints: Constraints
    pareto: list[ParetoFront]
    population: list[PopulationPoint]
    sensitivity: list[SensitivityRow]
    design_model: DesignModelOut
    export: GainExport
    optimiser: Optimiser
    measured: MeasuredComparison | None = Field(None, description="The rig's measured sync_error runs against the predictions "
                                                "at their configurations (None: a result of a version that did not compare).")


# ------------------------------------------------------------------------------------
# The design model from the job's inputs
# ------------------------------------------------------------------------------------


def _typed(ctx: JobContext, job_id: int, model, kind: str):
    try:
        return model.model_validate(ctx.job_results[job_id])
    except (KeyError, ValidationError):
        raise JobInputError(f"job {job_id} is not a {kind} result (design_model.{kind}_job_id)") from None


def build_design_model(ctx: JobContext, d: DesignModelParams | None) -> DesignModel:
    """The design rig of the job: the rig revision with the identified friction and nut masses."""
    rig = ctx.rig
    if rig is None:
        raise JobInputError("controller_tune needs a rig (rig_id)")
    revision = ctx.rig_revision
    if d is not None and d.rig_revision is not None:
        revision = d.rig_revision
        if revision not in ctx.rig_revisions:
            raise JobInputError(f"rig {ctx.rig_id} has no revision {revision}")
        rig = ctx.rig_revisions[revision]
    source = f"rig {ctx.rig_id} revision {revision}"
    friction = stderr = masses = mass_se = None
    f_source = m_source = None
    if d is not None and d.friction_fit_job_id is not None:
        fit = _typed(ctx, d.friction_fit_job_id, FrictionFitResult, "friction_fit")
        missing = [a for a in ("y1", "y2") if a not in fit.axes]
        if missing:
            raise JobInputError(f"friction_fit job {d.friction_fit_job_id} has no axis {', '.join(missing)}")
        friction = {a: {k: getattr(ax, k) for k in ("F_C", "F_S", "v_s", "delta", "F_v")} for a, ax in fit.axes.items()}
        stderr = {a: ax.stderr.model_dump() for a, ax in fit.axes.items()}
        f_source = f"friction_fit job {d.friction_fit_job_id}"
        if any(ax.asymmetric for ax in fit.axes.values()):
            f_source += " (positive-velocity set of an asymmetric fit)"
    if d is not None and d.mass_identify_job_id is not None:
        jid = d.mass_identify_job_id
        mi = _typed(ctx, jid, MassIdentifyResult, "mass_identify")
        if mi.m_y1 is None or mi.m_y2 is None:
            raise JobInputError(f"mass_identify job {jid} identified {'y1' if mi.m_y1 is not None else 'y2' if mi.m_y2 is not None else 'no axis'} "
                                "only; the design model needs both drives")
        x_g = mi.X_g if mi.X_g is not None else rig.X_g
        # eq. 21's mass less the stage share and the reflected drive mass of the revision the model starts from
        nut = implied_nut_masses({"m_y1": mi.m_y1, "m_y2": mi.m_y2}, stage_share=rig.stage_shares(x_g),
                                 reflected={a: rig.reflected_mass(a) for a in ("y1", "y2")})
        masses = {"y1": nut["m_y1"], "y2": nut["m_y2"]}
        mass_se = {"y1": mi.stderr.m_y1, "y2": mi.stderr.m_y2}
        m_source = f"mass_identify job {jid} (eq. 21 mass less the stage share at X_g = {x_g:g} m and the reflected drive mass of {source})"
    try:
        return design_model(rig, rig_source=source, friction=friction, friction_stderr=stderr, friction_source=f_source,
                            nut_masses=masses, nut_mass_stderr=mass_se, mass_source=m_source)
    except DesignModelError as exc:
        raise JobInputError(str(exc)) from None


def plant_variants(plant: RigParameters, model: DesignModel, n: int, seed: int) -> list[dict]:
    """``n`` plants around ``plant``: each identified friction parameter and nut mass with a standard
    error drawn as plant value + N(0, stderr) (independent: the fits keep no covariance), kept
    positive (a draw below a tenth of the value is set to that tenth)."""
    if n == 0:
        return []
    spread = [(v.parameter, v.stderr) for v in model.provenance
              if v.stderr is not None and v.stderr > 0 and (v.parameter.startswith("friction.") or v.parameter in ("m_y1", "m_y2"))]
    if not spread:
        raise JobInputError("plant_variants need identified values with standard errors: give design_model.friction_fit_job_id "
                            "or design_model.mass_identify_job_id")
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        friction = {a: plant.friction[a].to_dict() for a in ("y1", "y2")} if plant.friction is not None else None
        changes: dict = {}
        for name, se in spread:
            if name.startswith("friction."):
                if friction is None:
                    continue
                _, axis, key = name.split(".")
                friction[axis][key] = max(friction[axis][key] + se * rng.standard_normal(), 0.1 * friction[axis][key])
            else:
                value = getattr(plant, name)
                changes[name] = max(value + se * rng.standard_normal(), 0.1 * value)
        if friction is not None:
            changes["friction"] = friction
        out.append(changes)
    return out


# ------------------------------------------------------------------------------------
# The job
# ------------------------------------------------------------------------------------


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _metrics(c) -> ConfigMetrics:
    return ConfigMetrics(**{k: v for k, v in c.to_dict().items() if k not in ("X_g", "Z_g", "variant")})


def _worst(e) -> Worst:
    return Worst(**{k: _num(e.worst(k)) for k in ("sync_max", "tracking_max", "current_peak", "current_rms")}, feasible=e.feasible)


def _gain_rows(controller: str, res: TuneResult, default: dict) -> list[GainOut]:
    spec = CONTROLLERS[controller]
    rows = []
    for g in spec.gains:
        lo, hi = res.bounds.get(g.name, (None, None))
        rows.append(GainOut(name=g.name, value=res.tuned.gains[g.name], default=default[g.name], unit=g.unit,
                            tuned=g.name in res.tuned_names, lower=lo, upper=hi, description=g.description))
    for key in spec.options:
        rows.append(GainOut(name=key, value=res.tuned.gains[key], default=default[key], unit="", tuned=False,
                            description=f"option, one of {list(spec.options[key])}"))
    return rows


def _export(controller: str, dt: float, gains: dict, limit: float, model: DesignModel) -> GainExport:
    spec = CONTROLLERS[controller]
    rows = [ExportRow(parameter="dt", value=dt, unit="s", group="sampling", description="control period (sample time)")]
    rows += [ExportRow(parameter=g.name, value=gains[g.name], unit=g.unit, group="gain", description=g.description) for g in spec.gains]
    rows += [ExportRow(parameter=k, value=gains[k], unit="", group="option", description=f"one of {list(v)}")
             for k, v in spec.options.items()]
    rows.append(ExportRow(parameter="current_limit", value=limit, unit="A", group="limit", description="each drive's current limit"))
    rows += [ExportRow(parameter=p.parameter, value=p.value, unit=p.unit, group="design_model", description=p.source)
             for p in model.provenance]
    return GainExport(controller=controller, dt_s=dt, parameters=rows)


def _fronts(evaluations) -> list[ParetoFront]:
    feasible = [i for i, e in enumerate(evaluations) if e.feasible]
    out = []
    for against, unit_name in (("tracking_max", "m"), ("current_rms", "A")):
        pts = [(evaluations[i].worst("sync_max"), evaluations[i].worst(against)) for i in feasible]
        front = [feasible[j] for j in pareto_front(pts)]
        out.append(ParetoFront(against=against, unit=unit_name, points=[
            ParetoPoint(index=i, sync_max=evaluations[i].worst("sync_max"), other=evaluations[i].worst(against),
                        gains={k: v for k, v in evaluations[i].gains.items() if isinstance(v, float)}) for i in front]))
    return out


def _population(evaluations, fronts: list[ParetoFront]) -> list[PopulationPoint]:
    keep = {p.index for f in fronts for p in f.points}
    step = max(1, math.ceil(len(evaluations) / MAX_POPULATION_POINTS))
    idx = sorted(keep | set(range(0, len(evaluations), step)))
    return [PopulationPoint(index=i, sync_max=_num(evaluations[i].worst("sync_max")),
                            tracking_max=_num(evaluations[i].worst("tracking_max")),
                            current_rms=_num(evaluations[i].worst("current_rms")), feasible=evaluations[i].feasible) for i in idx]


@dataclass(frozen=True)
class _Reference:
    """Which reference a measured run's prediction runs on (:func:`_measured_reference`)."""

    source: Literal["own", "sinusoid", "tuning"]
    amplitude_m: float | None = None  # the sinusoid's, m
    peak_velocity: float | None = None  # the sinusoid's, m/s


def _measured_reference(channels: Container[str], meta: Mapping) -> _Reference:
    """The reference a measured run followed: its recorded y1_ref, y2_ref (``sim.REFERENCE_CHANNELS``);
    else the sinusoid its meta names (amplitude_m, peak_velocity); else, assumed, the tuning's
    trajectory. From the run's channel names and meta alone: the cost at submission
    (:func:`_measured_periods`) and the job (:func:`_measured_trajectory`) pick the same."""
    if all(c in channels for c in sim.REFERENCE_CHANNELS):
        return _Reference("own")
    a, v = meta_number(meta, "amplitude_m"), meta_number(meta, "peak_velocity")
    if a is not None and v is not None and a > 0 and v > 0:
        return _Reference("sinusoid", a, v)
    return _Reference("tuning")


def _measured_trajectory(p: ControllerTuneParams, ds, tuning: control.Trajectory) -> tuple[control.Trajectory, str, bool]:
    """The reference of :func:`_measured_reference`, built: (trajectory, what it is, assumed)."""
    ref = _measured_reference(ds.measurement, ds.meta)
    if ref.source == "own":
        return sim.recorded_reference(ds, p.dt_s), "the run's own reference (y1_ref, y2_ref)", False
    if ref.source == "sinusoid":
        a, v = ref.amplitude_m, ref.peak_velocity
        return control.sinusoid(amplitude_m=a, peak_velocity=v, dt=p.dt_s), \
            f"the sinusoid its meta names ({a * 1e3:g} mm at {v * 1e3:g} mm/s)", False
    return tuning, f"assumed: the tuning's trajectory ({tuning.description.get('kind', 'trajectory')})", True


def _not_compared(channels: Container[str], x_g: float | None, L: float | None) -> str | None:
    """Why :func:`compare_measured` passes over a measured run, or None: no y1 and y2 channels, no
    finite numeric meta.X_g, or (``L`` known: the rig's) an X_g beyond L/2."""
    if not all(c in channels for c in ("y1", "y2")):
        return "no y1 and y2 channels"
    if x_g is None:
        return "no finite numeric meta.X_g, the configuration to predict"
    if L is not None and x_g_beyond_half_l(x_g, L):
        return f"meta.X_g {x_g:g} m is beyond L/2 = {L / 2:g} m"
    return None


def compare_measured(ctx: JobContext, problem: TuneProblem, res: TuneResult, tuning: control.Trajectory) -> MeasuredComparison:
    """Each measured ``sync_error`` dataset the job read against the closed loop predicted at its
    configuration (meta X_g, Z_g) with the default and the tuned gains: the same runs as the
    tuning's (:func:`~ddfs.science.control.tuning.evaluate`, plant and design model moved to that
    configuration), on the run's own reference. The measured value is max |y2 - y1| of its scales."""
    p: ControllerTuneParams = ctx.params
    sets = [res.default.gains, res.tuned.gains]
    rows, skipped = [], []
    for ds in ctx.datasets:
        m, meta = ds.measurement, ds.meta
        x, z = meta_number(meta, "X_g"), meta_number(meta, "Z_g")
        why = _not_compared(m, x, ctx.rig.L)
        if why is not None:
            skipped.append(f"dataset {ds.id} ({ds.name}): {why}")
            continue
        z_assumed = z is None
        if z_assumed:
            z = problem.plant_rig.Z_g
        with sim.science_errors():
            traj, said, assumed = _measured_trajectory(p, ds, tuning)
            default, tuned = evaluate(replace(problem, configurations=[(x, z)], trajectory=traj, plant_variants=()),
                                      sets, tracking_limit=res.tracking_limit_m)
        measured = error_statistics(m["y2"] - m["y1"])["max"]
        d, t = _num(default.configurations[0].sync_max), _num(tuned.configurations[0].sync_max)
        named = str(meta.get("controller") or "").strip().lower() or None
        rows.append(MeasuredRow(dataset_id=ds.id, name=ds.name, X_g=x, Z_g=z, Z_g_assumed=z_assumed,
                                measured_controller=named, trajectory=said, trajectory_assumed=assumed,
                                measured_sync_max=measured, default_sync_max=d, tuned_sync_max=t,
                                default_error=relative_error(d, measured)))
    if not ctx.datasets:
        note = (f"No measured sync_error run of rig {ctx.rig_id}: predictions only (a dataset a job made, e.g. a "
                "simulate run, is not a measurement).")
    else:
        note = (f"{len(rows)} measured sync_error run(s) of rig {ctx.rig_id} against {p.controller} predicted at each run's "
                "configuration with the default and the tuned gains." + (f" Not compared: {'; '.join(skipped)}." if skipped else ""))
    return MeasuredComparison(rows=rows, skipped=skipped, note=note)


def tuning_problem(ctx: JobContext) -> tuple[TuneProblem, DesignModel]:
    """The job's tuning problem and its design model, from its parameters and inputs alone: the
    job's run builds it, and so does a worker that runs some of its runs (:class:`TuneStudy`)."""
    p: ControllerTuneParams = ctx.params
    model = build_design_model(ctx, p.design_model)
    plant_base = model.rig if p.design_model is not None and p.design_model.plant == "design_model" else ctx.rig
    with sim.science_errors():
        plant_rig = plant_base.with_changes(**p.plant) if p.plant else plant_base
        design_rig = model.rig.with_changes(**p.design) if p.design else model.rig
    xs = list(p.X_g_values) if p.X_g_values is not None else envelope_x_g(ctx.rig.L)
    configs = [(x, z) for z in p.Z_g_values for x in xs]
    bad = [x for x in xs if abs(x) > ctx.rig.L / 2]
    if bad:
        raise JobInputError(f"X_g_values {bad} m are beyond L/2 = {ctx.rig.L / 2:g} m")
    traj = sim.build_trajectory(p.trajectory, p.dt_s, p.duration_s)
    try:
        limit = p.current_limit_a if p.current_limit_a is not None else current_limit_of(plant_rig)
    except TuneError as exc:
        raise JobInputError(str(exc)) from None
    sim.loop_ready()
    variants = plant_variants(plant_rig, model, p.plant_variants, p.seed)
    problem = TuneProblem(controller=p.controller, plant_rig=plant_rig, design_rig=design_rig, trajectory=traj,
                          configurations=configs, tuned=p.tuned_gains or _numeric_gains(p.controller), current_limit_a=limit,
                          bounds=p.bounds, base_gains=p.gains, objective=p.objective, tracking_limit_m=p.tracking_limit_m,
                          min_decay_rate=p.min_decay_rate, sliding_limit=p.sliding_limit, model=p.model,
                          plant_options=p.plant_options(), errors=p.error_sources.sources(), noise_seed=p.noise.seed,
                          plant_variants=variants)
    return problem, model


class TuneStudy:
    """A tuning's runs by gain set, for :mod:`ddfs.jobs.fanout`: an item is a gain set, its
    result the gain set's runs over the envelope (:meth:`ConfigurationMetrics.as_row`)."""

    def __init__(self, problem: TuneProblem):
        self.problem = problem
        self._envelope: Envelope | None = None
        # a worker of concurrency > 1 runs batches of one job on several threads at once
        self._building = threading.Lock()

    def envelope(self) -> Envelope:
        """The problem's envelope, its plants built at the first call, once (also ``tune``'s in
        the job's own process, which runs batches of its study too)."""
        if self._envelope is None:
            with self._building:
                if self._envelope is None:
                    with sim.science_errors():
                        self._envelope = Envelope(self.problem)
        return self._envelope

    def run_items(self, items: list, *, workers: int | None, check) -> list:
        runs = self.envelope().run_sets(items, workers=workers, progress=lambda done, total: check())
        return [[c.as_row() for c in r] for r in runs]


def _study(ctx: JobContext) -> TuneStudy:
    return TuneStudy(tuning_problem(ctx)[0])


class _TuneProgress:
    """A tuning job's progress: the gain sets ``tune`` reports evaluated (:meth:`evaluated`, its
    ``progress``) and, while the next sets' batches run over the workers, the share of them done
    (:meth:`batches`), both as a fraction of the tuning's ``budget`` of gain sets."""

    def __init__(self, ctx: JobContext, budget: int):
        self._ctx, self._budget = ctx, budget
        self._evaluated = 0  # as tune last reported

    def evaluated(self, done: int, budget: int, message: str) -> None:
        """``tune``'s ``progress``: ``done`` of at most ``budget`` gain sets evaluated."""
        self._evaluated = done
        self._ctx.progress(min(done / budget, 0.99), message)

    def batches(self, sets: int, done: int, total: int) -> None:
        """``done`` of the ``total`` batches of the next ``sets`` gain sets have run."""
        self._ctx.progress(min((self._evaluated + sets * done / total) / self._budget, 0.99),
                           f"{self._evaluated} gain sets evaluated; {done} of {total} batches of the next {sets} done")


def _fanned_out(ctx: JobContext, study: TuneStudy | None, progress: _TuneProgress):
    """``tune``'s ``run_sets`` over the workers (``ctx.fanout``) on ``study``, or None (no fan-out:
    on this job's cores); each evaluation's batches move ``progress``."""
    if study is None:
        return None
    problem = study.problem
    periods = len(problem.configurations) * (1 + len(problem.plant_variants)) * problem.trajectory.n_steps

    def run_sets(sets: list[dict]):
        rows = ctx.fanout.map(study, sets, periods_per_item=periods,
                              progress=lambda done, total: progress.batches(len(sets), done, total))
        return [[ConfigurationMetrics.from_row(r) for r in runs] for runs in rows]

    return run_sets


def run(ctx: JobContext) -> JobOutput:
    p: ControllerTuneParams = ctx.params
    problem, model = tuning_problem(ctx)
    traj, limit, variants, configs = problem.trajectory, problem.current_limit_a, problem.plant_variants, problem.configurations
    progress = _TuneProgress(ctx, evaluation_budget(len(dict.fromkeys(problem.tuned)), p.popsize, p.maxiter))
    study = TuneStudy(problem) if ctx.fanout is not None else None  # its envelope is tune's too
    with sim.science_errors():
        try:
            res = tune(problem, seed=p.seed, popsize=p.popsize, maxiter=p.maxiter, progress=progress.evaluated,
                       run_sets=_fanned_out(ctx, study, progress),
                       envelope=study.envelope if study is not None else None)
        except TuneError as exc:
            raise JobInputError(str(exc)) from None
    if ctx.datasets:
        ctx.progress(0.99, f"predicting {len(ctx.datasets)} measured run(s)")
    measured = compare_measured(ctx, problem, res, traj)
    default = res.default.gains
    evaluated = (res.default,) + res.evaluations  # the default gains are an evaluated set too (index 0)
    fronts = _fronts(evaluated)
    n_sets = 1 + len(res.evaluations) + 2 * len(res.tuned_names)
    ratio = res.default.objective / res.tuned.objective if res.tuned.objective > 0 and math.isfinite(res.default.objective) else None
    result = ControllerTuneResult(
        controller=p.controller, objective=p.objective, model=p.model, dt_s=traj.dt, duration_s=traj.n_steps * traj.dt,
        trajectory=traj.description, gains=_gain_rows(p.controller, res, default), tuned_gains=res.tuned.gains,
        default_gains=default, improvement=ratio, default_worst=_worst(res.default), tuned_worst=_worst(res.tuned),
        configurations=[ConfigRow(X_g=d.X_g, Z_g=d.Z_g, variant=d.variant, default=_metrics(d), tuned=_metrics(t))
                        for d, t in zip(res.default.configurations, res.tuned.configurations)],
        constraints=Constraints(tracking_limit_m=res.tracking_limit_m, current_limit_a=limit, min_decay_rate=p.min_decay_rate,
                                sliding_limit=p.sliding_limit),
        pareto=fronts, population=_population(evaluated, fronts),
        sensitivity=[SensitivityRow(**s, unit=next(g.unit for g in CONTROLLERS[p.controller].gains if g.name == s["gain"]))
                     for s in res.sensitivity],
        design_model=DesignModelOut(plant=p.design_model.plant if p.design_model else "rig",
                                    values=[ModelValue(**v.to_dict()) for v in model.provenance]),
        export=_export(p.controller, traj.dt, res.tuned.gains, limit, model),
        optimiser=Optimiser(method="scipy.optimize.differential_evolution (best1bin, Latin hypercube start, deferred updating, "
                                   "feasibility rule)", seed=p.seed, popsize=p.popsize, maxiter=p.maxiter,
                            generations=res.generations, gain_sets=n_sets, runs=n_sets * len(configs) * (1 + len(variants)),
                            converged=res.converged,
                            message=res.message),
        measured=measured)
    worst = res.tuned.objective
    return JobOutput(result=result, message=(f"worst {p.objective} {worst * 1e6:.3g} µm (default {res.default.objective * 1e6:.3g} µm)"
                                             + ("" if res.tuned.feasible else "; no feasible gain set found")))


#: Values a closed-loop run's reference holds per control period: the 8 rows of position,
#: velocity, acceleration and jerk of both axes, and their stacked copy the loop reads.
REFERENCE_VALUES_PER_PERIOD = 2 * len(REFERENCE_ROWS)


def _held(periods: float, runs_at_once: int) -> float:
    """Values a reference of ``periods`` control periods and ``runs_at_once`` metrics-only runs on it hold."""
    return REFERENCE_VALUES_PER_PERIOD * periods + runs_at_once * min(periods, METRICS_CHUNK) * sim.RUN_OUTPUTS


def _measured_periods(p: ControllerTuneParams, ds: InputSize, tuning_periods: float) -> float | None:
    """Control periods of the reference a measured run's prediction runs on, the one
    :func:`_measured_reference` picks (its own, its meta's sinusoid, the tuning's); None when
    :func:`compare_measured` skips the run (:func:`_not_compared`; the cost knows no rig, so a run
    beyond L/2 is counted)."""
    if _not_compared(ds.ranges, ds.x_g, None) is not None:
        return None
    ref = _measured_reference(ds.ranges, ds.meta)
    if ref.source == "own":
        return (ds.span("time") or 0.0) / p.dt_s + 1
    if ref.source == "sinusoid":
        return sinusoid_period_s(ref.amplitude_m, ref.peak_velocity) / p.dt_s
    return tuning_periods


def _cost(p: ControllerTuneParams, inputs: Sequence[InputSize]) -> Cost:
    """What a tuning holds at once, over every run it makes. Its runs are metrics-only (no channel
    is kept): each holds its reference (:data:`REFERENCE_VALUES_PER_PERIOD` a control period) and
    buffers of at most METRICS_CHUNK periods x the loop's outputs. The tuning's runs (the default
    gains, differential evolution's population, the sensitivity) go one per core on the tuning's
    trajectory; then each measured sync_error run the job reads is predicted by two runs side by
    side (default and tuned gains) on its own reference, the tuning's still held. The number of
    runs is bounded by the schema (popsize, maxiter, tuned gains, envelope) and by ``max_datasets``,
    the time they take by the job's time limit."""
    cores = available_cores()
    periods = sim.run_duration_s(p.trajectory, p.duration_s) / p.dt_s
    n_cfg = len(p.X_g_values or ENVELOPE_X_G_OVER_L) * len(p.Z_g_values) * (1 + p.plant_variants)
    runs = evaluation_budget(len(p.tuned_gains or _numeric_gains(p.controller)), p.popsize, p.maxiter) * n_cfg
    tuning = _held(periods, cores)
    what = f"{runs} metrics-only tuning runs of {periods:.3g} control periods, {cores} at a time"
    compared = {ds.id: n for ds in inputs if (n := _measured_periods(p, ds, periods)) is not None}
    if compared:
        longest = max(compared, key=compared.get)
        side_by_side = min(2, cores)
        comparing = REFERENCE_VALUES_PER_PERIOD * periods + _held(compared[longest], side_by_side)
        what += (f", and {2 * len(compared)} comparison runs on the {len(compared)} measured sync_error run(s) it reads (the "
                 f"rig's when the request names none), "
                 f"{side_by_side} at a time, on references of up to {compared[longest]:.3g} periods (dataset {longest})")
        if comparing > tuning:
            return Cost(values=comparing, parameters=("dt_s", "duration_s", "trajectory", "dataset_ids"),
                        what=what + f"; the comparison of dataset {longest} holds its reference and the tuning's "
                                    f"({REFERENCE_VALUES_PER_PERIOD} values a period) and {side_by_side} x "
                                    f"{min(compared[longest], METRICS_CHUNK):.3g} periods x {sim.RUN_OUTPUTS} outputs at once")
    return Cost(values=tuning, parameters=("duration_s", "dt_s", "trajectory"),
                what=what + f"; the tuning holds its reference ({REFERENCE_VALUES_PER_PERIOD} values a period) and {cores} x "
                            f"{min(periods, METRICS_CHUNK):.3g} periods x {sim.RUN_OUTPUTS} outputs at once")


register(JobKind(
    name="controller_tune", title="Controller tuning over the CoG envelope",
    description="Differential evolution over a controller's gains: the worst-case (over an X_g x Z_g envelope) maximum "
                "synchronous error minimised, tracking no worse than the default gains, the drives within their current "
                "limit, the linearised loop stable with a margin and an SMC inside its boundary layer; on a design model "
                "from a rig revision, a friction_fit and a mass_identify; the rig's measured sync_error runs (all of them "
                "when no dataset is named) against the predictions at their configurations. Gains: " + sim.gain_help(),
    params=ControllerTuneParams, result=ControllerTuneResult, run=run, views=("controller_tune",), needs_rig=True,
    input_kinds=("sync_error",), max_datasets=20, measured_inputs=True, rig_measurements=("sync_error",),
    job_inputs="identification_job_ids", rig_revisions="design_revisions", cost=_cost, cost_reads_inputs=True,
    prepare=sim.loop_ready, study=_study,
))
