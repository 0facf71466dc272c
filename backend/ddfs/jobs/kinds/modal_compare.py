"""``modal_compare``: the model's natural frequencies against a measurement campaign, per
centre-of-gravity configuration (Table 4's layout, Figs. 10-12's trends), optionally several
rig revisions and both models, with the error of predictions at configurations held out of
a model update (``fit_on``).

Measured modes come from ``modal_table`` datasets, from ``frf``/``hammer``/``sweep_sine``
datasets (extracted here with the ``modal_extract`` parameters in ``extract``), and from
earlier ``modal_extract`` results (``modal_extract_job_ids``). Each dataset's configuration is
its ``meta.Z_g``/``meta.X_g`` (the rig's value where the meta has none, which the result notes);
modes of several sources at one configuration are merged (the same mode when within
``merge_rtol``; the first source's shape is kept, since shapes of different hits are scaled
differently). Only a modal_extract's measured modes count (accepted or picked); its candidates
stay on its own page. Where shapes exist, a pair below ``mac_floor`` is refused and the measured
mode reported unpaired, with the reason.

``run`` gathers (:func:`_gather`), calls the science (:func:`_compare`, which is
:func:`~ddfs.science.comparison.compare_modes`), draws the FRF overlays (:func:`_overlays`)
and composes the result and its message.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from pydantic import Field

from ddfs.jobs.context import InputDataset, JobContext, JobInputError, JobOutput
from ddfs.jobs.kinds import frf_estimate as frf_job
from ddfs.jobs.kinds import modal_extract as extract_job
from ddfs.jobs.kinds.model_update import _location, _real_shape
from ddfs.jobs.registry import JobKind, Params, register
from ddfs.jobs.results import Result, ResultPart, unit
from ddfs.jobs.units import PERCENT
from ddfs.science.comparison import MeasuredConfiguration, MeasuredMode, ModelCase, compare_modes, same_configuration
from ddfs.science.comparison.modal import DEFAULT_TREND_POINTS, ModalComparison, merge_modes
from ddfs.science.dynamics import MODELS, frf
from ddfs.science.dynamics.kinematics import is_location
from ddfs.science.dynamics.mac import COMPARISON_MAC_FLOOR
from ddfs.science.errors import InvalidInput
from ddfs.science.identification.frf_estimate import FrfEstimate
from ddfs.science.identification.updating import FITTABLE
from ddfs.science.jsonable import jsonable
from ddfs.science.rig import RigParameters

#: Lines per FRF overlay (measured, coherence, each model): about 1.4 Hz apart between 20 and
#: 450 Hz, five or more lines in the half-power band of a 2 % damped mode above 35 Hz.
FRF_OVERLAY_LINES = 300
#: Significant digits of the overlay arrays, which are drawn and never computed on: a
#: millionth of the value, far below the 1 % noise of a measured FRF, and half the JSON.
FRF_OVERLAY_DIGITS = 6


class Configuration(Params):
    Z_g: float = Field(description="Centre-of-gravity height, m.")
    X_g: float = Field(description="Centre-of-gravity offset along x, m.")


class ModalCompareParams(Params):
    models: list[str] = Field(["paper", "two_dof"], min_length=1, max_length=len(MODELS), description="Models to compare: paper (5-DOF), two_dof (eq. 34-35).")
    revisions: list[int] = Field(default_factory=list, max_length=20, description="Further revisions of the rig to compare beside the job's (e.g. before and after updating).")
    modal_extract_job_ids: list[int] = Field(default_factory=list, max_length=100, description="Earlier modal_extract jobs whose modes are measured modes.")
    extract: extract_job.ModalExtractParams = Field(default_factory=lambda: extract_job.ModalExtractParams(f_min=20.0, f_max=450.0),
                                                    description="How FRF and time-record datasets are turned into modes here.")
    merge_rtol: float = Field(0.01, gt=0, lt=0.5, description="Modes of several sources at one configuration closer than this (relative) are one mode.")
    mac_floor: float = Field(COMPARISON_MAC_FLOOR, ge=0, le=1, description=(
        "Where shapes exist, a measured mode pairs only with a model mode whose MAC reaches this; otherwise it is unpaired "
        "(default 0.5: below it the model shape describes less of the measured one than it leaves out)."), json_schema_extra=unit(""))
    trend_points: int = Field(DEFAULT_TREND_POINTS, ge=0, le=2000, description="Points per axis of the model trend curves (0: none).")
    fit_on: list[Configuration] = Field(default_factory=list, max_length=100, description="Configurations to update the model on; the others are predicted.")
    update_parameters: list[str] = Field(["k_e1", "k_e2", "k_bx", "k_bz"], description=f"Fields model updating fits, from: {', '.join(FITTABLE)}.")
    n_starts: int = Field(8, ge=1, le=100, description="Local fits of model updating from different starts.")
    seed: int = Field(0, description="Seed of the random starting values.")
    bound_factor: float = Field(10.0, gt=1, description="Updated parameters stay within [start/f, start*f].")


Revision = int | str | None


class ComparisonRowOut(ResultPart):
    """One measured mode beside its model mode (Table 4's layout plus the configuration)."""

    mode: int
    name: str | None
    Z_g: float = Field(json_schema_extra=unit("m"))
    X_g: float = Field(json_schema_extra=unit("m"))
    model: str
    revision: Revision
    model_hz: float | None = Field(json_schema_extra=unit("Hz"))
    measured_hz: float = Field(json_schema_extra=unit("Hz"))
    relative_error: float | None = Field(description="|model - measured| / measured.", json_schema_extra=unit(""))
    mac: float | None = Field(json_schema_extra=unit(""))
    fitted: bool | None = Field(None, description="Prediction rows: the configuration was fitted on (else held out).")
    measured_std_hz: float | None = Field(None, description="Spread (standard deviation) of the measured frequency over the stable "
                                          "orders of its column of the stabilisation diagram; None for a modal_table's mode.",
                                          json_schema_extra=unit("Hz"))
    unpaired_reason: str | None = Field(None, description="Why the measured mode has no model mode (None when paired).")


class ErrorSummary(ResultPart):
    model: str
    revision: Revision
    n: int
    max_error: float | None = Field(json_schema_extra=unit(""))
    mean_error: float | None = Field(json_schema_extra=unit(""))
    unpaired: int
    fitted: bool | None = None
    stage: str | None = Field(None, description="Prediction summaries: before or after updating.")


class TrendPoint(ResultPart):
    Z_g: float = Field(json_schema_extra=unit("m"))
    X_g: float = Field(json_schema_extra=unit("m"))
    measured_hz: float = Field(json_schema_extra=unit("Hz"))
    model_hz: float | None = Field(json_schema_extra=unit("Hz"))
    mode: int = Field(description="Model mode the measured point was paired with.")


class TrendOut(ResultPart):
    """A tracked model mode over Z_g or X_g (the other fixed), with the measured points on it."""

    model: str
    revision: Revision
    axis: Literal["Z_g", "X_g"]
    fixed: dict[str, float] = Field(json_schema_extra=unit("m"))
    mode: int
    name: str
    values_m: list[float] = Field(json_schema_extra=unit("m"))
    frequency_hz: list[float] = Field(json_schema_extra=unit("Hz"))
    tracking_mac_min: float = Field(json_schema_extra=unit(""))
    measured: list[TrendPoint]


class PredictionOut(ResultPart):
    """Model updated on ``fit_on``, errors at the configurations held out."""

    fit_on: list[dict[str, float]] = Field(description="{Z_g, X_g} of each configuration fitted on.", json_schema_extra=unit("m"))
    parameters: dict[str, float]
    initial: dict[str, float]
    rows: list[ComparisonRowOut]
    before: list[ComparisonRowOut]
    summary: list[ErrorSummary]
    unidentifiable: list[dict[str, Any]]
    alternatives: list[dict[str, Any]]
    updated: dict[str, Any] = Field(description="The updated rig parameters.")


class OverlayModel(ResultPart):
    model: str
    revision: Revision
    re: list[float]
    im: list[float]


class FrfOverlay(ResultPart):
    """A measured FRF beside each model's between the same points."""

    dataset_id: int
    dataset_name: str
    Z_g: float = Field(json_schema_extra=unit("m"))
    X_g: float = Field(json_schema_extra=unit("m"))
    input: str
    output: str
    channel: str
    quantity: str
    unit: str
    frequency_hz: list[float] = Field(json_schema_extra=unit("Hz"))
    measured_re: list[float]
    measured_im: list[float]
    coherence: list[float | None] = Field(json_schema_extra=unit(""))
    models: list[OverlayModel]
    modes_hz: list[float] = Field(json_schema_extra=unit("Hz"))


class PairingOut(ResultPart):
    """How the measured modes of one configuration were paired with one model case's modes."""

    Z_g: float = Field(json_schema_extra=unit("m"))
    X_g: float = Field(json_schema_extra=unit("m"))
    model: str
    revision: Revision
    measured_hz: list[float] = Field(json_schema_extra=unit("Hz"))
    model_hz: list[float] = Field(json_schema_extra=unit("Hz"))
    model_names: list[str]
    method: Literal["mac", "order"]
    model_index: list[int | None] = Field(description="Per measured mode: the paired model mode (0-based, rigid mode included).")
    mac: list[float | None] = Field(json_schema_extra=unit(""))
    mac_matrix: list[list[float]] | None = Field(description="Measured (rows) against elastic model modes (columns).", json_schema_extra=unit(""))
    measured_rows: list[int] = Field(description="Measured mode of each mac_matrix row.")
    model_columns: list[int] = Field(description="Model mode of each mac_matrix column.")
    mac_floor: float | None = Field(None, description="Least MAC of a pair (None: paired by order).", json_schema_extra=unit(""))
    unpaired_reasons: list[str | None] = Field(default_factory=list, description="Per measured mode: why it is unpaired (None when paired).")


class CaseOut(ResultPart):
    model: str
    revision: Revision


class ConfigurationOut(ResultPart):
    Z_g: float = Field(json_schema_extra=unit("m"))
    X_g: float = Field(json_schema_extra=unit("m"))
    n_modes: int
    sources: list[dict[str, Any]]


class ModalCompareResult(Result):
    rows: list[ComparisonRowOut]
    summary: list[ErrorSummary]
    pairings: list[PairingOut] = Field(description="Per configuration and model case: the pairing method, MACs and indices.")
    trends: list[TrendOut]
    prediction: PredictionOut | None
    cases: list[CaseOut]
    configurations: list[ConfigurationOut]
    frf_overlays: list[FrfOverlay]
    notes: list[str]
    rig_id: int | None


def _config_of(ds: InputDataset, rig: RigParameters, notes: list[str]) -> tuple[float, float]:
    out = []
    for key in ("Z_g", "X_g"):
        value = ds.meta.get(key)
        if value is None:
            value = getattr(rig, key)
            notes.append(f"dataset {ds.id} ({ds.name}) has no meta.{key}: the rig's {key} = {value} m was used")
        out.append(float(value))
    return out[0], out[1]


def _modes_of_result(result: dict, source: str) -> list[MeasuredMode]:
    """A modal_extract result's measured modes (:func:`~ddfs.jobs.kinds.modal_extract.measured_modes`:
    the accepted or picked ones, never its candidates); shapes on corner accelerometer channels
    (``acc_c1_z``) become signed real amplitudes at model locations (``c1.z``) for MAC pairing."""
    return [MeasuredMode(float(m["frequency_hz"]), _real_shape(m.get("shape") or {}), m.get("damping_ratio"), source)
            for m in extract_job.measured_modes(result)]


def _spreads(result: dict) -> dict[float, float]:
    """A modal_extract result's frequency spread per measured mode, by its frequency (the rows of
    the comparison carry the measured frequency exactly as it was extracted)."""
    return {float(m["frequency_hz"]): float(m["frequency_std_hz"]) for m in extract_job.measured_modes(result)
            if m.get("frequency_std_hz") is not None}


def _with_spreads(result: dict, spreads: dict[float, float]) -> None:
    """Each comparison row's ``measured_std_hz`` (the uncertainty the pages draw as an error bar)."""
    pred = result.get("prediction") or {}
    for row in [*result.get("rows", []), *pred.get("rows", []), *pred.get("before", [])]:
        row["measured_std_hz"] = spreads.get(row["measured_hz"])


def _modal_table_modes(ds: InputDataset, rig: RigParameters, notes: list[str]) -> dict[tuple[float, float], list[MeasuredMode]]:
    """Modes of a modal_table per configuration: its Z_g/X_g columns, else its meta, else the rig's."""
    m = ds.measurement
    n = m.channel("frequency").length
    columns = [m[key] if key in m else None for key in ("Z_g", "X_g")]
    if any(c is None for c in columns):
        z, x = _config_of(ds, rig, notes)
        columns = [np.full(n, z) if columns[0] is None else columns[0], np.full(n, x) if columns[1] is None else columns[1]]
    out: dict[tuple[float, float], list[MeasuredMode]] = {}
    for f, zg, xg in zip(m["frequency"], *columns):
        out.setdefault((float(zg), float(xg)), []).append(MeasuredMode(float(f), None, None, f"dataset {ds.id}"))
    return out


@dataclass(frozen=True)
class _OverlayInput:
    """An impact record whose FRF may be drawn over the models' at its configuration."""

    dataset: InputDataset
    estimate: FrfEstimate
    configuration: tuple[float, float]
    modes: list[MeasuredMode]


@dataclass
class _Measured:
    """What the inputs measured: modes per configuration (several sources merged), where each
    configuration's modes came from, each extracted frequency's spread, the impact records to
    overlay, and the notes met on the way."""

    merge_rtol: float
    per_config: dict[tuple[float, float], list[MeasuredMode]] = field(default_factory=dict)
    sources: dict[tuple[float, float], list[dict]] = field(default_factory=dict)
    spreads: dict[float, float] = field(default_factory=dict)
    overlays: list[_OverlayInput] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def add(self, cfg: tuple[float, float], modes: list[MeasuredMode], source: dict) -> tuple[float, float]:
        key = next((k for k in self.per_config if same_configuration(k, cfg)), cfg)
        self.per_config[key] = merge_modes(self.per_config.get(key, []), modes, self.merge_rtol)
        self.sources.setdefault(key, []).append(source)
        return key

    def configurations(self) -> list[MeasuredConfiguration]:
        return [MeasuredConfiguration(z, x, tuple(sorted(modes, key=lambda m: m.frequency_hz)), f"Z_g={z:g} m X_g={x:g} m")
                for (z, x), modes in sorted(self.per_config.items()) if modes]


def _model_cases(ctx: JobContext, p: ModalCompareParams) -> list[ModelCase]:
    """The model cases to compare (every model of the job's revision and of ``revisions``), after
    checking the names the parameters give."""
    unknown = [m for m in p.models if m not in MODELS]
    if unknown:
        raise JobInputError(f"unknown model(s) {', '.join(unknown)}; models are {', '.join(MODELS)}")
    bad = [n for n in p.update_parameters if n not in FITTABLE]
    if bad:
        raise JobInputError(f"cannot fit {', '.join(bad)}; fittable parameters are {', '.join(FITTABLE)}")
    missing = [r for r in p.revisions if r not in ctx.rig_revisions]
    if missing:
        raise JobInputError(f"rig {ctx.rig_id} has no revision(s) {', '.join(map(str, missing))}")
    rigs = {ctx.rig_revision: ctx.rig, **{r: ctx.rig_revisions[r] for r in p.revisions}}
    return [ModelCase(params, model, rev) for rev, params in rigs.items() for model in p.models]


def _gather_record(ctx: JobContext, p: ModalCompareParams, ds: InputDataset, measured: _Measured) -> None:
    """The modes of one frf/hammer/sweep_sine dataset, extracted as a modal_extract job would
    with ``p.extract`` (its accepted modes; candidates are not measured modes)."""
    cfg = _config_of(ds, ctx.rig, measured.notes)
    sub = replace(ctx, datasets=[ds], params=p.extract)
    try:
        extracted = extract_job.run(sub).result
    except JobInputError as exc:
        raise JobInputError(f"dataset {ds.id} ({ds.name}): {exc}") from None
    modes = _modes_of_result(extracted, f"dataset {ds.id}")
    measured.spreads.update(_spreads(extracted))
    if not modes:
        measured.notes.append(f"dataset {ds.id} ({ds.name}): no modes found between {p.extract.f_min} and {p.extract.f_max} Hz")
    key = measured.add(cfg, modes, {"dataset_id": ds.id, "kind": ds.kind, "n_modes": len(modes)})
    if ds.kind == "hammer":
        est, _ = frf_job.estimate_hammer(replace(sub, params=p.extract.frf), p.extract.frf)
        measured.overlays.append(_OverlayInput(ds, est, key, modes))


def _gather_job(ctx: JobContext, jid: int, result: dict, measured: _Measured) -> None:
    """The measured modes of an earlier modal_extract job, at its configuration."""
    if "modes" not in result:
        raise JobInputError(f"job {jid} is not a modal_extract result (it has no modes)")
    if result.get("Z_g") is None or result.get("X_g") is None:
        measured.notes.append(f"modal_extract job {jid} has no Z_g/X_g: the rig's configuration was used")
    cfg = tuple(float(getattr(ctx.rig, key) if result.get(key) is None else result[key]) for key in ("Z_g", "X_g"))
    measured.add(cfg, _modes_of_result(result, f"job {jid}"), {"job_id": jid, "kind": "modal_extract"})
    measured.spreads.update(_spreads(result))


def _gather(ctx: JobContext, p: ModalCompareParams) -> _Measured:
    """Every input's measured modes, by configuration (see the module docstring)."""
    measured = _Measured(p.merge_rtol)
    n_records = sum(d.kind != "modal_table" for d in ctx.datasets)
    done = 0
    for ds in ctx.datasets:
        if ds.kind == "modal_table":
            for cfg, modes in _modal_table_modes(ds, ctx.rig, measured.notes).items():
                measured.add(cfg, modes, {"dataset_id": ds.id, "kind": ds.kind})
            continue
        done += 1
        ctx.progress(0.6 * done / max(1, n_records), f"modes of dataset {ds.id}")
        _gather_record(ctx, p, ds, measured)
    for jid, result in ctx.job_results.items():
        _gather_job(ctx, jid, result, measured)
    for (z, x), modes in sorted(measured.per_config.items()):
        # MAC pairing needs a shape on every mode; one shapeless source turns the whole
        # configuration to pairing by order, which the result says
        if modes and any(m.shape for m in modes) and not all(m.shape for m in modes):
            measured.notes.append(f"Z_g={z:g} m X_g={x:g} m: some modes have no shape, so this configuration is paired by frequency order")
    return measured


def _compare(ctx: JobContext, p: ModalCompareParams, cases: list[ModelCase], configs: list[MeasuredConfiguration]) -> ModalComparison:
    """The science: :func:`~ddfs.science.comparison.compare_modes` with the job's settings; the
    updated parameters are bounded around the rig's values (inertias left out of the rig
    around eq. 22's)."""
    start = {n: getattr(ctx.rig, n) if getattr(ctx.rig, n) is not None else getattr(ctx.rig, f"{n}_effective")
             for n in p.update_parameters}
    bounds = {n: (v / p.bound_factor, v * p.bound_factor) for n, v in start.items()}
    fit_on = [(c.Z_g, c.X_g) for c in p.fit_on]
    try:
        return compare_modes(cases, configs, trend_points=p.trend_points or None, fit_on=fit_on or None,
                             update_parameters=p.update_parameters, update_bounds=bounds, n_starts=p.n_starts,
                             rng=np.random.default_rng(p.seed), mac_floor=p.mac_floor)
    except InvalidInput as exc:
        raise JobInputError(str(exc)) from None


def _digits(values) -> list[float]:
    return [float(f"{v:.{FRF_OVERLAY_DIGITS}g}") for v in values]


def _overlay(item: _OverlayInput, cases: list[ModelCase], band: tuple[float, float], notes: list[str]) -> dict | None:
    """Measured FRF at the hit's own response channel (else the first mapped one) beside each
    model's FRF between the same points, accelerance, with the identified modes. A model that
    has no such point (a DOF the 2-DOF model lacks) is left out of the overlay with a note."""
    ds, est, cfg = item.dataset, item.estimate, item.configuration
    hit = ds.meta.get("hit")
    if not hit:
        return None
    dofs = ds.meta.get("response_dofs") or {}
    locations = {o: dofs.get(o) or _location(o) for o in est.output_names}
    mapped = [o for o, loc in locations.items() if loc]
    if not mapped:
        return None
    out_ch = next((o for o in mapped if locations[o] == hit), mapped[0])
    k = est.output_names.index(out_ch)
    f = est.frequency_hz
    band_idx = np.nonzero((f >= band[0]) & (f <= band[1]))[0]
    if band_idx.size < 2:
        return None
    idx = band_idx[:: max(1, band_idx.size // FRF_OVERLAY_LINES)]
    H = est.H[k, 0, idx]
    fl = f[idx]
    models = []
    for case in cases:
        points = [loc for loc in dict.fromkeys((hit, locations[out_ch])) if not is_location(case.params, loc, model=case.model)]
        if points:
            notes.append(f"FRF overlay of dataset {ds.id}: the {case.label} model has no point {', '.join(points)}; not drawn")
            continue
        Hm = frf(case.params, input=hit, output=locations[out_ch], frequency_hz=fl, quantity="accelerance",
                 model=case.model, Z_g=cfg[0], X_g=cfg[1])
        models.append({"model": case.model, "revision": case.revision, "re": _digits(Hm.real), "im": _digits(Hm.imag)})
    return {"dataset_id": ds.id, "dataset_name": ds.name, "Z_g": cfg[0], "X_g": cfg[1], "input": hit,
            "output": locations[out_ch], "channel": out_ch, "quantity": "accelerance", "unit": "m/(N s^2)",
            "frequency_hz": fl.tolist(), "measured_re": _digits(H.real), "measured_im": _digits(H.imag),
            "coherence": _digits(est.coherence[k, 0, idx]), "models": models,
            "modes_hz": sorted(m.frequency_hz for m in item.modes)}


def _overlays(measured: _Measured, cases: list[ModelCase], band: tuple[float, float]) -> list[dict]:
    """One overlay per configuration, the first impact record's (a y hit where there is one),
    which keeps the result of a 9-configuration campaign well below 1 MB."""
    overlays, drawn = [], set()
    order = sorted(measured.overlays, key=lambda o: (o.configuration, o.dataset.meta.get("hit") != "c1.y", o.dataset.id))
    for item in order:
        if item.configuration in drawn:
            continue
        ov = _overlay(item, cases, band, measured.notes)
        if ov is not None:
            overlays.append(ov)
            drawn.add(item.configuration)
    return overlays


def _unpaired_notes(out: ModalComparison) -> list[str]:
    """One note per model case whose pairing left measured modes out, with the reasons."""
    by_case: dict[tuple, list[str]] = {}
    for r in out.rows:
        if r.model_hz is None:
            by_case.setdefault((r.model, r.revision), []).append(
                f"{r.measured_hz:.1f} Hz at Z_g={r.Z_g:g} m X_g={r.X_g:g} m ({r.unpaired_reason})")
    return [f"{model} r{revision}: {len(items)} measured mode(s) unpaired: " + "; ".join(items)
            for (model, revision), items in by_case.items()]


def _message(ctx: JobContext, out: ModalComparison, n_configs: int) -> str:
    """The job's one line: the 5-DOF model's errors at the job's revision (else the first case's),
    saying so when nothing was paired, and the held-out error after updating."""
    first = next((s for s in out.summary if s["model"] == "paper" and s["revision"] == ctx.rig_revision), out.summary[0])
    head = f"{n_configs} configuration(s); {first['model']} r{first['revision']}: "
    if first["max_error"] is None:
        message = head + f"no measured mode paired ({first['unpaired']} unpaired)"
    else:
        message = head + f"max error {PERCENT(first['max_error']):.1f} %, mean {PERCENT(first['mean_error']):.1f} %"
        if first["unpaired"]:
            message += f", {first['unpaired']} unpaired"
    if out.prediction is not None:
        held = next((s for s in out.prediction.summary if s["stage"] == "after" and s["fitted"] is False), None)
        if held is None:
            message += "; updated on every configuration, none held out"
        elif held["max_error"] is not None:
            message += f"; held-out after updating: max {PERCENT(held['max_error']):.1f} %"
    return message


def run(ctx: JobContext) -> JobOutput:
    p: ModalCompareParams = ctx.params
    cases = _model_cases(ctx, p)
    measured = _gather(ctx, p)
    configs = measured.configurations()
    if not configs:
        raise JobInputError("no measured modes: give modal_table, frf or hammer datasets, or modal_extract_job_ids")
    ctx.progress(0.7, f"{len(configs)} configuration(s), {len(cases)} model case(s)")
    out = _compare(ctx, p, cases, configs)
    ctx.progress(0.9, "FRF overlays")
    overlays = _overlays(measured, cases, (p.extract.f_min, p.extract.f_max))
    result = out.to_dict()
    _with_spreads(result, measured.spreads)
    result.update({
        "cases": [{"model": c.model, "revision": c.revision} for c in cases],
        "configurations": [{"Z_g": c.Z_g, "X_g": c.X_g, "n_modes": len(c.modes), "sources": measured.sources[c.key]} for c in configs],
        "frf_overlays": overlays, "notes": measured.notes + _unpaired_notes(out), "rig_id": ctx.rig_id,
    })
    return JobOutput(result=jsonable(result), message=_message(ctx, out, len(configs)))


register(JobKind(
    name="modal_compare", title="Model against bench: natural frequencies",
    description="Model modes (both models, several revisions) paired with measured modes by MAC or frequency order at every "
                "configuration, Table 4's errors, Z_g/X_g trends, FRF overlays and the error of predictions at held-out configurations.",
    params=ModalCompareParams, result=ModalCompareResult, run=run, views=("modal_compare",), input_kinds=("modal_table", "frf", "hammer", "sweep_sine"), needs_rig=True,
    job_inputs="modal_extract_job_ids", rig_revisions="revisions", measured_inputs=True,
    cost=lambda p, inputs: frf_job.welch_cost(p.extract.frf, inputs, prefix="extract.frf."), cost_reads_inputs=True,
))
