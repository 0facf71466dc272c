"""``modal_extract``: modal parameters (frequency, damping, shape, MPC) by LSCF with a
stabilisation diagram and LSFD residues, or by peak picking with half-power damping."""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

import numpy as np
from pydantic import Field

from ddfs.jobs.context import JobContext, JobInputError, JobOutput
from ddfs.jobs.kinds import frf_estimate as frf_job
from ddfs.jobs.kinds._inputs import frf_matrix, same_grid
from ddfs.jobs.registry import JobKind, Params, register
from ddfs.jobs.results import Result, ResultPart, unit
from ddfs.science.identification.modal_extract import extract_modes, pole_from_frequency_damping
from ddfs.science.identification.mode_confirmation import MIN_MPC, MIN_MPC_FRFS, ConfirmationCriteria
from ddfs.science.identification.pole_selection import StabilityCriteria

_DEFAULTS = StabilityCriteria()
_CONFIRM = ConfirmationCriteria()


class PickedPole(Params):
    """One pole chosen on the stabilisation diagram."""

    frequency_hz: float = Field(gt=0, description="Natural frequency.", json_schema_extra=unit("Hz"))
    damping_ratio: float = Field(gt=0, lt=1, description="Damping ratio (fraction of critical), as the diagram shows it (window-corrected).",
                                 json_schema_extra=unit(""))


class ModalExtractParams(Params):
    f_min: float | None = Field(None, ge=0, description=(
        "Lower end of the band. Default: from the data (the first line whose coherence reaches min_coherence, "
        "or the first line above 0 Hz when the coherence says nothing)."), json_schema_extra=unit("Hz"))
    f_max: float | None = Field(None, gt=0, description="Upper end of the band. Default: from the data, as f_min.",
                                json_schema_extra=unit("Hz"))
    max_order: int | None = Field(None, ge=2, le=200, description=(
        "Highest LSCF model order. Default: the diagram grows (32, 48, 64, 96, 128, 160, as far as the band's lines allow) "
        "until the accepted modes stop changing, so a wide band at fine resolution gets the order it needs."))
    method: Literal["lscf", "peak"] = Field("lscf", description="lscf (stabilisation diagram + LSFD) or peak (half-power damping).")
    n_modes: int | None = Field(None, ge=1, le=100, description="Report at most this many modes (those that explain the most of the FRFs).")
    frf_kind: Literal["receptance", "mobility", "accelerance"] | None = Field(
        None, description="What the FRFs are (for the residual terms); from the dataset's meta.quantity, else accelerance.")
    window_tau_s: float | None = Field(None, ge=frf_job.MIN_TIME_S, le=frf_job.MAX_TIME_S, description="Exponential window of the data, to correct the damping (from the dataset when omitted).", json_schema_extra=unit("s"))
    frequency_tol: float = Field(_DEFAULTS.frequency_tol, gt=0, description="Stability: relative frequency change between orders (default 1 %, as PolyMAX and modalsd).",
                                 json_schema_extra=unit(""))
    damping_tol: float = Field(_DEFAULTS.damping_tol, gt=0, description="Stability: relative damping change between orders (default 5 %, as PolyMAX and modalsd).",
                               json_schema_extra=unit(""))
    mac_min: float = Field(_DEFAULTS.mac_min, gt=0, le=1, description="Stability: least MAC between the shapes of consecutive orders (default 0.98).",
                           json_schema_extra=unit(""))
    max_damping: float = Field(_DEFAULTS.max_damping, gt=0, lt=1, description=(
        "Poles damped more than this ratio are not physical modes (default 0.2); raise it for heavily damped structures."), json_schema_extra=unit(""))
    cluster_distance: float = Field(_DEFAULTS.cluster_distance, gt=0, le=0.2, description=(
        "Width of a column of the diagram: relative frequency distance of poles grouped as one mode (default 1 %)."), json_schema_extra=unit(""))
    min_cluster_fraction: float = Field(_DEFAULTS.min_cluster_fraction, gt=0, le=1, description=(
        "A column is a candidate when it has a pole stable in frequency at this fraction of the orders from where it first "
        "appears to the highest order (default 0.5): true modes persist, noise poles come and go."), json_schema_extra=unit(""))
    min_stable_orders: int = Field(_DEFAULTS.min_stable_orders, ge=1, le=100, description=(
        "... and at this many orders at least (default 3)."))
    min_contribution: float = Field(_CONFIRM.min_contribution, ge=0, le=1e6, description=(
        "A candidate is a mode when it explains at least this many frequency lines' worth of noise power near its resonance "
        "(default 20; a pole fitted to noise explains about one): the noise the coherence states (H1 random error) where it "
        "is informative, else what the fit leaves. 0 switches the test off."), json_schema_extra=unit(""))
    min_share: float = Field(_CONFIRM.min_share, ge=0, le=1, description=(
        "... and, without a peak of the summed FRF in its half-power band, holds at least this share of it there (default 0.05)."),
        json_schema_extra=unit(""))
    min_coherence: float = Field(_CONFIRM.min_coherence, ge=0, le=1, description=(
        "... and the coherence at the mode reaches this where it is informative (more than one average; default 0.5). "
        "Also the level that sets the default band."), json_schema_extra=unit(""))
    min_mpc: float = Field(_CONFIRM.min_mpc, ge=0, le=1, description=(
        f"... and, on {MIN_MPC_FRFS} FRFs or more, its residues (judged among the modes) reach this modal phase collinearity "
        f"(MPC; default {MIN_MPC:g}): a lightly damped mode's residues lie on one line of the complex plane, a noise pole's "
        "scatter. Strongly non-proportional damping (a local damper) gives complex modes: lower it there; 0 switches the "
        "test off."), json_schema_extra=unit(""))
    merge_half_widths: float = Field(_CONFIRM.merge_half_widths, ge=0, le=100, description=(
        "A weaker candidate this many half-power half-widths of a stronger one, shaped alike and without a peak of its own, "
        "is the same resonance split over two poles and is merged into it (default 1.5; 0 never merges)."), json_schema_extra=unit(""))
    poles: list[PickedPole] | None = Field(None, min_length=1, max_length=100, description=(
        "Poles picked on the stabilisation diagram: LSFD runs on exactly these instead of the automatic selection."))
    from_job_id: int | None = Field(None, ge=1, description="The modal_extract job whose diagram the poles were picked on (lineage).")
    frf: frf_job.FrfEstimateParams = Field(default_factory=frf_job.FrfEstimateParams,
                                            description="How to estimate FRFs first when the inputs are sweep-sine or impact records.")


FIT_MAX_LINES = 2000


class ModeQualityOut(ResultPart):
    """The quality record of a mode or candidate (science.identification.mode_confirmation.ModeQuality)."""

    n_stable_orders: int = Field(description="Orders at which its column is fully stable.")
    n_orders: int = Field(description="Orders at which its column holds a pole stable in frequency.")
    span_orders: int = Field(description="Orders from the column's first appearance to the highest order.")
    frequency_std_hz: float | None = Field(json_schema_extra=unit("Hz"))
    damping_std: float | None = Field(json_schema_extra=unit(""))
    mpc: float = Field(json_schema_extra=unit(""))
    mpd_deg: float | None = Field(description="None with one channel (one component has no phase scatter).", json_schema_extra=unit("deg"))
    contribution: float | None = Field(description="Energy it explains near its resonance, in frequency lines' worth of noise power.",
                                       json_schema_extra=unit(""))
    share: float | None = Field(description="Its share of the summed FRF in its half-power band.", json_schema_extra=unit(""))
    indicator_peak_db: float | None = Field(description="Prominence of the summed FRF's peak in its half-power band (None: no peak).",
                                            json_schema_extra=unit("dB"))
    indicator_peak_hz: float | None = Field(json_schema_extra=unit("Hz"))
    coherence: float | None = Field(description="Coherence at the mode (None where it says nothing).", json_schema_extra=unit(""))


class ExtractedModeOut(ResultPart):
    frequency_hz: float = Field(json_schema_extra=unit("Hz"))
    damping_ratio: float = Field(json_schema_extra=unit(""))
    shape: dict[str, tuple[float, float]] = Field(description="Complex shape (re, im) per channel, largest component 1.")
    mpc: float = Field(description="Modal phase collinearity (1: a real, normal mode).", json_schema_extra=unit(""))
    mpd_deg: float = Field(description="Mean phase deviation of the shape (0: a real, normal mode).", json_schema_extra=unit("deg"))
    frequency_std_hz: float | None = Field(description="Spread (standard deviation) of the frequency over the stable orders of its column.",
                                           json_schema_extra=unit("Hz"))
    damping_std: float | None = Field(description="Spread of the damping ratio over the stable orders of its column.", json_schema_extra=unit(""))
    n_stable_orders: int = Field(description="Orders at which the mode's column is fully stable (0 without a column).")
    quality: ModeQualityOut | None = Field(None, description="What the diagram and the data say of it (None for peak picking).")
    verdict: Literal["accepted", "picked", "rejected", "merged", "not stable", "beyond n_modes", "peak"] = Field(
        "accepted", description="accepted / picked / peak: a mode; otherwise why the candidate is not one.")
    reasons: list[str] = Field(default_factory=list, description="The tests it failed, with their figures.")
    found_by: Literal["diagram", "peak search", "peak"] | None = Field(None, description=(
        "diagram: a column of the band's stabilisation diagram; peak search: a column of a local diagram at a peak the "
        "diagram's modes did not explain (its reasons say which); peak: peak picking. None: a result stored before it was "
        "recorded."))


class BandOut(ResultPart):
    f_min_hz: float = Field(json_schema_extra=unit("Hz"))
    f_max_hz: float = Field(json_schema_extra=unit("Hz"))
    source: str = Field(description="Where the band came from: given, or the data's.")


class PoleOut(ResultPart):
    frequency_hz: float = Field(json_schema_extra=unit("Hz"))
    damping_ratio: float = Field(json_schema_extra=unit(""))
    stable_frequency: bool
    stable_damping: bool
    stable_shape: bool


class OrderOut(ResultPart):
    order: int = Field(description="LSCF model order (denominator degree).")
    poles: list[PoleOut]


class SelectedPole(ResultPart):
    order: int | None = Field(description="Model order the pole was taken from (None for peak picking).")
    frequency_hz: float = Field(json_schema_extra=unit("Hz"))
    damping_ratio: float = Field(json_schema_extra=unit(""))


class StabilityCriteriaOut(ResultPart):
    frequency_tol: float = Field(json_schema_extra=unit(""))
    damping_tol: float = Field(json_schema_extra=unit(""))
    mac_min: float = Field(json_schema_extra=unit(""))
    max_damping: float = Field(json_schema_extra=unit(""))
    cluster_distance: float = Field(json_schema_extra=unit(""))
    min_cluster_fraction: float = Field(json_schema_extra=unit(""))
    min_stable_orders: int


class ColumnOut(ResultPart):
    """A column of the diagram: poles stable in frequency over several orders at one frequency."""

    frequency_hz: float = Field(json_schema_extra=unit("Hz"))
    damping_ratio: float = Field(json_schema_extra=unit(""))
    frequency_std_hz: float = Field(json_schema_extra=unit("Hz"))
    damping_std: float = Field(json_schema_extra=unit(""))
    n_orders: int = Field(description="Orders holding a pole of the column stable in frequency.")
    n_full_orders: int = Field(description="Orders holding a fully stable pole of the column.")
    span_orders: int = Field(description="Orders from the column's first appearance to the highest order.")
    order: int = Field(description="Order at which the column is drawn as selected.")
    selected: bool


class StabilisationOut(ResultPart):
    method: Literal["lscf", "peak"]
    f_min_hz: float = Field(json_schema_extra=unit("Hz"))
    f_max_hz: float = Field(json_schema_extra=unit("Hz"))
    window_tau_s: float | None = Field(json_schema_extra=unit("s"))
    criteria: StabilityCriteriaOut | None = None
    orders: list[OrderOut] = Field(description="Poles per model order (empty for peak picking).")
    columns: list[ColumnOut] = Field(default_factory=list, description="Every column of stable poles, kept or not.")
    selected: list[SelectedPole]
    selection: Literal["automatic", "picked", "peaks"] = Field(description="How the modes were chosen.")
    warnings: list[str] = Field(default_factory=list)


class FrfFitOut(ResultPart):
    """Measured and fitted FRF of the strongest channel over the band (in the FRF's own unit)."""

    channel: str
    frequency_hz: list[float] = Field(json_schema_extra=unit("Hz"))
    measured_re: list[float]
    measured_im: list[float]
    fitted_re: list[float]
    fitted_im: list[float]


class ModalExtractResult(Result):
    modes: list[ExtractedModeOut] = Field(description="The modes the data confirm (or the picked poles): what is measured.")
    candidates: list[ExtractedModeOut] = Field(default_factory=list, description=(
        "Stable columns that are not modes, each with its verdict and reasons (LSCF only)."))
    band: BandOut | None = None
    coherence_informative: bool = Field(False, description="Whether the coherence said something (more than one average) and was used.")
    converged: bool | None = Field(None, description="Whether the automatic order growth found the same modes at two steps (None with max_order).")
    stabilisation: StabilisationOut
    frf_fit: FrfFitOut | None = None
    window_tau_s: float | None = Field(description="Exponential window the damping was corrected for.", json_schema_extra=unit("s"))
    frf_kind: Literal["receptance", "mobility", "accelerance"]
    warnings: list[str] = Field(description="Why modes the data seem to hold were not reported, limits met; empty when all is clear.")
    auto_mac: list[list[float]] = Field(description="MAC between the reported modes' shapes (1 on the diagonal); empty with one channel.",
                                        json_schema_extra=unit(""))
    max_order: int | None = Field(description="Highest LSCF model order of the diagram (None for peak picking).")
    channels: list[str] = Field(description="FRF channels the shapes are given on.")
    from_job_id: int | None = Field(None, description="The modal_extract job whose diagram the poles were picked on.")
    Z_g: float | None = Field(None, description="Centre-of-gravity height of the measured configuration.", json_schema_extra=unit("m"))
    X_g: float | None = Field(None, description="Centre-of-gravity offset of the measured configuration.", json_schema_extra=unit("m"))


#: Verdicts of a reported mode (what is measured); every other verdict is a candidate's.
MODE_VERDICTS = ("accepted", "picked", "peak")


def measured_modes(result: dict) -> list[dict]:
    """The modes of a stored modal_extract (or modal_analysis) result that count as measured:
    its ``modes`` whose verdict is one of :data:`MODE_VERDICTS` (a result stored before verdicts
    existed has accepted modes only). Candidates, which the data did not confirm, are never
    measured: they stay on the job's own page."""
    return [m for m in result.get("modes", []) if m.get("verdict", "accepted") in MODE_VERDICTS]


def _frf_fit(f, H, names, fit_f, fit_H) -> dict:
    """The measured and the fitted FRF of the strongest channel over the band, for the page."""
    k = int(np.argmax(np.abs(fit_H).max(axis=1)))
    band = (f >= fit_f[0]) & (f <= fit_f[-1])
    step = max(1, int(band.sum()) // FIT_MAX_LINES)
    measured = H[k][band][::step]
    fitted = fit_H[k][::step]
    return {"channel": names[k], "frequency_hz": f[band][::step].tolist(),
            "measured_re": measured.real.tolist(), "measured_im": measured.imag.tolist(),
            "fitted_re": fitted.real.tolist(), "fitted_im": fitted.imag.tolist()}


def _coherence_channel(m, frf_name: str) -> str | None:
    """The coherence that says how much of ``frf_name``'s output the inputs explain: the output's
    multiple coherence (``<out>__coh``), else the pair's ordinary one (``<out>__<in>__coh``). With
    several inputs the ordinary coherence of one pair is low wherever the other inputs drive the
    output, however clean the data."""
    output = frf_name.split("__")[0]
    for name in (f"{output}__coh", f"{frf_name}__coh"):
        if name in m:
            return name
    return None


def _frf_datasets(ctx: JobContext, p: ModalExtractParams) -> tuple:
    """FRFs, names, window, quantity and (coherence, averages) of ``frf`` datasets (the coherence from
    their coherence channels where every FRF has one, :func:`_coherence_channel`; the averages from
    their meta)."""
    parts = [frf_matrix(d) for d in ctx.datasets]
    f = same_grid([pt[0] for pt in parts])
    H = np.vstack([pt[1] for pt in parts])
    names = [n if len(parts) == 1 else f"{d.id}:{n}" for d, pt in zip(ctx.datasets, parts) for n in pt[2]]
    tau = p.window_tau_s
    if tau is None:
        taus = {d.meta.get("window_tau_s") for d in ctx.datasets}
        if len(taus) > 1:
            raise JobInputError("the FRF datasets were made with different exponential windows; extract them separately")
        tau = taus.pop()
    quantities = {d.meta.get("quantity") for d in ctx.datasets} - {None}
    if p.frf_kind is None and len(quantities) > 1:
        raise JobInputError(f"the FRF datasets mix {', '.join(sorted(quantities))}; extract them separately")
    quantity = p.frf_kind or (quantities.pop() if quantities else None)
    coherence = None
    channels = [(d.measurement, _coherence_channel(d.measurement, n)) for d, pt in zip(ctx.datasets, parts) for n in pt[2]]
    if all(name is not None for _, name in channels):
        coherence = np.vstack([m[name] for m, name in channels])
    averages = {d.meta.get("n_averages") for d in ctx.datasets}
    n_averages = min(averages) if None not in averages else None
    return f, H, names, tau, quantity, coherence, n_averages


def _criteria(p: ModalExtractParams) -> tuple[StabilityCriteria, ConfirmationCriteria]:
    stability = StabilityCriteria(frequency_tol=p.frequency_tol, damping_tol=p.damping_tol, mac_min=p.mac_min, max_damping=p.max_damping,
                                  cluster_distance=p.cluster_distance, min_cluster_fraction=p.min_cluster_fraction,
                                  min_stable_orders=p.min_stable_orders)
    confirmation = ConfirmationCriteria(min_contribution=p.min_contribution, min_share=p.min_share, min_coherence=p.min_coherence,
                                        min_mpc=p.min_mpc, merge_half_widths=p.merge_half_widths)
    return stability, confirmation


def run(ctx: JobContext) -> JobOutput:
    p: ModalExtractParams = ctx.params
    if p.f_min is not None and p.f_max is not None and p.f_max <= p.f_min:
        raise JobInputError(f"f_max ({p.f_max} Hz) must exceed f_min ({p.f_min} Hz)")
    kinds = {d.kind for d in ctx.datasets}
    if kinds == {"frf"}:
        f, H, names, tau, quantity, coherence, n_averages = _frf_datasets(ctx, p)
    elif "frf" in kinds:
        raise JobInputError("mix of frf datasets and time records; extract them separately")
    else:
        sub = replace(ctx, params=p.frf)
        est, extra = (frf_job.estimate_hammer if kinds == {"hammer"} else frf_job.estimate_sweep)(sub, p.frf)
        f = est.frequency_hz
        H = est.H.reshape(-1, f.size)
        names = [o if len(est.input_names) == 1 else f"{o}__{i}" for o in est.output_names for i in est.input_names]
        tau = p.window_tau_s or extra.get("window_tau_s")
        quantity = p.frf_kind or frf_job.quantity_of(sub.datasets[0].measurement, est.output_names)
        # Each output's multiple coherence for every FRF of that output (see _coherence_channel)
        coherence = np.repeat(est.multiple_coherence[:, None, :], len(est.input_names), axis=1).reshape(-1, f.size)
        n_averages = est.n_averages
    ctx.progress(0.3, "poles over model orders")
    stability, confirmation = _criteria(p)
    quantity = quantity if quantity in ("receptance", "mobility", "accelerance") else "accelerance"
    picked = None
    if p.poles is not None:
        picked = pole_from_frequency_damping([q.frequency_hz for q in p.poles], [q.damping_ratio for q in p.poles])
    f_max = None if p.f_max is None else min(p.f_max, float(f[-1]))
    ex = extract_modes(f, H, f_min=p.f_min, f_max=f_max, max_order=p.max_order, method=p.method, n_modes=p.n_modes,
                       channel_names=names, window_tau_s=tau, stability=stability, confirmation=confirmation, frf_kind=quantity,
                       poles=picked, coherence=coherence, n_averages=n_averages)
    result = ex.to_dict()
    if ex.fit_frf is not None:
        result["frf_fit"] = _frf_fit(f, H, names, ex.fit_frequency_hz, ex.fit_frf)
    result["window_tau_s"] = tau
    result["frf_kind"] = quantity
    result["channels"] = names
    result["from_job_id"] = p.from_job_id
    for key in ("Z_g", "X_g"):
        if key in ctx.datasets[0].meta:
            result[key] = ctx.datasets[0].meta[key]
    message = (f"{len(result['modes'])} modes" + (f", {len(ex.candidates)} candidates not confirmed" if ex.candidates else "")
               + (f" ({len(ex.warnings)} warnings)" if ex.warnings else ""))
    return JobOutput(result=result, message=message)


register(JobKind(
    name="modal_extract", title="Modal parameter extraction",
    description="Natural frequencies (Hz), damping ratios and shapes by LSCF (stabilisation diagram, LSFD residues) or peak picking.",
    params=ModalExtractParams, result=ModalExtractResult, run=run, views=("modal_extract",),
    input_kinds=("frf", "hammer", "sweep_sine"), min_datasets=1,
    cost=lambda p, inputs: frf_job.welch_cost(p.frf, inputs, prefix="frf."), cost_reads_inputs=True,
))
