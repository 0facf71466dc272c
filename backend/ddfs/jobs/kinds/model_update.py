"""``model_update``: fit the 5-DOF model's stiffnesses (or masses, inertias) so its natural
frequencies match measured ones at one or several centre-of-gravity configurations."""

from __future__ import annotations

import re

import numpy as np
from pydantic import Field

from ddfs.jobs.context import JobContext, JobInputError, JobOutput
from ddfs.jobs.kinds.modal_extract import measured_modes
from ddfs.jobs.registry import JobKind, Params, register
from ddfs.jobs.results import Result, ResultPart, unit
from ddfs.jobs.units import PERCENT
from ddfs.science.identification.updating import FITTABLE, Target, TargetMode, update_model


class TargetModeIn(Params):
    frequency_hz: float = Field(ge=0, description="Measured natural frequency.", json_schema_extra=unit("Hz"))
    name: str | None = Field(None, description="Mode name in the paper's words, for pairing by name.")
    shape: dict[str, float] | None = Field(None, description="Real shape at DOFs or corner directions (c1.z ...), for MAC pairing.")


class TargetIn(Params):
    Z_g: float | None = Field(None, description="Centre-of-gravity height of this configuration.", json_schema_extra=unit("m"))
    X_g: float | None = Field(None, description="Centre-of-gravity offset along x of this configuration.", json_schema_extra=unit("m"))
    modes: list[TargetModeIn] = Field(min_length=1, max_length=100)
    label: str | None = None


# Accelerometer channel names the measured shapes may use ("acc_c1_z" or "c1.z") -> model location.
SHAPE_CHANNEL = re.compile(r"^(?:acc_)?(c[1-4])[._]([xyz])$")


def _location(channel: str) -> str | None:
    m = SHAPE_CHANNEL.match(channel.split("__")[0])
    return f"{m.group(1)}.{m.group(2)}" if m else None


def _real_shape(shape: dict[str, list[float]]) -> dict[str, float] | None:
    """A measured complex shape as signed real amplitudes at model locations, for MAC pairing
    (sign from the phase: normal modes are in phase or in anti-phase)."""
    out = {}
    for channel, (re_, im_) in shape.items():
        loc = _location(channel)
        if loc is not None:
            out[loc] = float(np.sign(re_) * np.hypot(re_, im_)) if re_ != 0 else 0.0
    return out if len(out) >= 2 else None


class ModelUpdateParams(Params):
    parameters: list[str] = Field(["k_e1", "k_e2", "k_bx", "k_bz"], description=f"Rig fields to fit, from: {', '.join(FITTABLE)}.")
    modal_extract_job_ids: list[int] = Field(default_factory=list, max_length=100, description="modal_extract jobs whose modes are measured targets.")
    targets: list[TargetIn] = Field(default_factory=list, max_length=100, description="Measured modes typed in, per configuration.")
    n_starts: int = Field(12, ge=1, le=200, description="Local fits from different starting values.")
    seed: int = Field(0, description="Seed of the random starting values (reproducible results).")
    bound_factor: float = Field(10.0, gt=1, description="Each parameter is bounded to [start/f, start*f].")


class PairedConfiguration(ResultPart):
    label: str | None
    Z_g: float = Field(json_schema_extra=unit("m"))
    X_g: float = Field(json_schema_extra=unit("m"))


class PairedMode(ResultPart):
    """A measured mode and the model mode it was paired with."""

    configuration: PairedConfiguration
    mode: int = Field(description="0-based index of the measured mode in its configuration (as the target lists them).")
    model_mode: int | None = Field(None, description="0-based index of the paired model mode, in order of model frequency.")
    name: str | None = Field(description="The measured mode's name, when given.")
    model_name: str
    model_hz: float = Field(json_schema_extra=unit("Hz"))
    measured_hz: float = Field(json_schema_extra=unit("Hz"))
    relative_error: float | None = Field(description="|model - measured| / measured (None at 0 Hz).", json_schema_extra=unit(""))


class ParameterUncertainty(ResultPart):
    stderr: float | None = Field(description="Standard error, in the parameter's SI unit.")
    relative_per_percent: float | None = Field(description="Relative change caused by a 1 % frequency error.", json_schema_extra=unit(""))


class Unidentifiable(ResultPart):
    parameter: str
    reason: str


class WeakParameter(ResultPart):
    """A parameter the frequencies determine only weakly (more than 10 % per 1 % frequency error)."""

    parameter: str
    relative_per_percent: float = Field(description="Relative change caused by a 1 % error in every frequency.", json_schema_extra=unit(""))
    singular_value_ratio: float = Field(description="s_k / s_max of the Jacobian direction that carries most of it.", json_schema_extra=unit(""))
    direction: dict[str, float] = Field(description="That singular direction's large components (log-parameters).")
    reason: str


class Identifiability(ResultPart):
    """The numbers behind unidentifiable and weakly_determined (frequency rows of the log-space Jacobian)."""

    null_ratio: float = Field(description="Singular value ratio below which a direction counts as exactly undetermined.", json_schema_extra=unit(""))
    weak_per_percent: float = Field(description="Threshold on relative_per_percent for weakly determined.", json_schema_extra=unit(""))
    singular_value_ratios: list[float] = Field(description="s_k / s_max, largest first.", json_schema_extra=unit(""))
    relative_per_percent: dict[str, float | None] = Field(description="Per parameter (None in a null direction).", json_schema_extra=unit(""))


class ShapeMac(ResultPart):
    configuration: str | None
    mode: int = Field(description="0-based index of the measured mode in its configuration.")
    mac: float = Field(description="MAC of the measured shape with the paired model shape.", json_schema_extra=unit(""))


class Alternative(ResultPart):
    parameters: dict[str, float]
    cost: float = Field(json_schema_extra=unit(""))
    name_agreement: int = Field(description="Measured modes whose name matches the paired model mode.")


class TargetOut(ResultPart):
    label: str | None
    Z_g: float | None = Field(json_schema_extra=unit("m"))
    X_g: float | None = Field(json_schema_extra=unit("m"))
    frequencies_hz: list[float] = Field(json_schema_extra=unit("Hz"))


class ModelUpdateResult(Result):
    parameters: dict[str, float] = Field(description="Fitted values, SI (units as in the rig parameter schema).")
    initial: dict[str, float] = Field(description="Starting values, SI.")
    updated: dict = Field(description="The whole rig parameter set with the fitted values (applied by POST /jobs/{id}/apply).")
    before: list[PairedMode]
    after: list[PairedMode]
    uncertainty: dict[str, ParameterUncertainty]
    unidentifiable: list[Unidentifiable]
    weakly_determined: list[WeakParameter] = Field(default_factory=list)
    identifiability: Identifiability | None = None
    shapes: list[ShapeMac] = Field(default_factory=list, description="MAC of every measured mode that has a shape.")
    ties: dict[str, str] = Field(default_factory=dict, description="Fields set equal to a fitted parameter.")
    cost: float = Field(description="0.5 * sum of squared relative residuals.", json_schema_extra=unit(""))
    alternatives: list[Alternative]
    pairing: list[str] = Field(description="Pairing method per configuration (mac, name, order).")
    n_starts: int
    targets: list[TargetOut]


def _from_modal_tables(ctx: JobContext) -> list[Target]:
    targets = []
    for ds in ctx.datasets:
        m = ds.measurement
        z = m["Z_g"] if "Z_g" in m else np.full(m.channel("frequency").length, ds.meta.get("Z_g", np.nan))
        x = m["X_g"] if "X_g" in m else np.full(m.channel("frequency").length, ds.meta.get("X_g", np.nan))
        configs: dict[tuple[float, float], list[TargetMode]] = {}
        for f, zg, xg in zip(m["frequency"], z, x):
            key = (None if np.isnan(zg) else float(zg), None if np.isnan(xg) else float(xg))
            configs.setdefault(key, []).append(TargetMode(float(f)))
        for (zg, xg), modes in configs.items():
            targets.append(Target(modes=tuple(modes), Z_g=zg, X_g=xg, label=f"dataset {ds.id} Z_g={zg} X_g={xg}"))
    return targets


def _from_jobs(ctx: JobContext) -> list[Target]:
    targets = []
    for jid, result in ctx.job_results.items():
        # Shapes on corner accelerometers let the pairing use MAC: a missed or extra mode
        # then does not shift every pair above it.
        modes = tuple(TargetMode(float(mo["frequency_hz"]), None, _real_shape(mo.get("shape") or {})) for mo in measured_modes(result))
        if not modes:
            raise JobInputError(f"modal_extract job {jid} found no modes")
        targets.append(Target(modes=modes, Z_g=result.get("Z_g"), X_g=result.get("X_g"), label=f"job {jid}"))
    return targets


def run(ctx: JobContext) -> JobOutput:
    p: ModelUpdateParams = ctx.params
    unknown = [n for n in p.parameters if n not in FITTABLE]
    if unknown:
        raise JobInputError(f"cannot fit {', '.join(unknown)}; fittable parameters are {', '.join(FITTABLE)}")
    targets = _from_modal_tables(ctx) + _from_jobs(ctx) + [Target.from_dict(t.model_dump()) for t in p.targets]
    if not targets:
        raise JobInputError("no measured modes: give modal_table datasets, modal_extract_job_ids or targets")
    ctx.progress(0.1, f"{len(targets)} configuration(s), {p.n_starts} starts")
    # Inertias left out of the rig come from eq. 22: start from those values.
    start = {n: getattr(ctx.rig, n) if getattr(ctx.rig, n) is not None else getattr(ctx.rig, f"{n}_effective") for n in p.parameters}
    bounds = {n: (v / p.bound_factor, v * p.bound_factor) for n, v in start.items()}
    res = update_model(ctx.rig, targets, parameters=p.parameters, bounds=bounds, n_starts=p.n_starts, rng=np.random.default_rng(p.seed))
    result = res.to_dict()
    result["targets"] = [{"label": t.label, "Z_g": t.Z_g, "X_g": t.X_g, "frequencies_hz": [mo.frequency_hz for mo in t.modes]} for t in targets]
    worst = max((abs(r["relative_error"]) for r in res.after if r.get("relative_error") is not None), default=0.0)
    return JobOutput(result=result, message=f"largest error after updating {PERCENT(worst):.2f} %")


register(JobKind(
    name="model_update", title="Model updating",
    description="Bounded least squares in log-parameter space, several starts: fit rig parameters so model frequencies match measured ones.",
    params=ModelUpdateParams, result=ModelUpdateResult, run=run, views=("model_update",),
    input_kinds=("modal_table",), needs_rig=True, job_inputs="modal_extract_job_ids",
))
