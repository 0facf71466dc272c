"""``modal_analysis``: natural frequencies and mode shapes of a rig's model (eq. 13-18)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ddfs.jobs.context import JobContext, JobOutput
from ddfs.jobs.registry import JobKind, Params, register
from ddfs.jobs.results import Result, ResultPart, unit
from ddfs.science.dynamics import modes
from ddfs.science.presets import table3_comparison
from ddfs.science.rig import RigParameters


class ModalAnalysisParams(Params):
    model: Literal["paper", "two_dof"] = Field("paper", description="The paper's 5-DOF model, or the normal 2-DOF model (eq. 34-35).")
    Z_g: float | None = Field(None, description="Centre-of-gravity height (the rig's value when omitted).", json_schema_extra=unit("m"))
    X_g: float | None = Field(None, description="Centre-of-gravity offset along x (the rig's value when omitted).", json_schema_extra=unit("m"))


class ModeOut(ResultPart):
    """One mode of the model (eq. 17-18)."""

    index: int = Field(description="0-based, in order of frequency.")
    frequency_hz: float = Field(json_schema_extra=unit("Hz"))
    name: str = Field(description="Mode name in the paper's words, from the kinetic energy shares.")
    role: str = Field(description="The mode's identity at this configuration (rigid, axial, low-order torsion, high-order "
                                  "torsion, pitch), assigned one to one by the kinetic energy shares: pitch is the mode with "
                                  "the largest pitch share.")
    shape: dict[str, float] = Field(description="Mass-normalised shape per DOF (m or rad per sqrt(kg)).")
    energy_share: dict[str, float] = Field(description="Share of the kinetic energy per DOF.", json_schema_extra=unit(""))
    strain_share: dict[str, float] = Field(description="Share of the strain energy per spring group.", json_schema_extra=unit(""))


class Configuration(ResultPart):
    X_g: float = Field(json_schema_extra=unit("m"))
    Z_g: float = Field(json_schema_extra=unit("m"))


class Table3Row(ResultPart):
    """One row of the paper's Table 3 beside this rig's model at Table 3's configuration
    (Z_g = X_g = 0) and Table 4's measurement. The one shape of this comparison: the rig page
    (``GET /api/v1/rigs/{id}/modes``) and the ``modal_analysis`` result both carry it."""

    row: str = Field(description="Table 3 row (w_1 ... w_5).")
    paper_name: str
    paper_hz: float = Field(description="Frequency printed in Table 3.", json_schema_extra=unit("Hz"))
    paper_vector: list[float] = Field(description="Mode vector printed in Table 3 (largest component 1; mixes m and rad).")
    model_name: str
    model_hz: float = Field(description="This rig's model at Z_g = X_g = 0.", json_schema_extra=unit("Hz"))
    model_shape_scaled: list[float] = Field(description="This rig's shape scaled as Table 3 prints its vectors.")
    frequency_error: float | None = Field(description="|model - Table 3| / Table 3, a fraction (None at 0 Hz).", json_schema_extra=unit(""))
    mac: float = Field(description="MAC of Table 3's printed vector with this rig's shape, over the five DOFs.", json_schema_extra=unit(""))
    shape_clear: bool = Field(description="Whether the 5-DOF model can produce the printed vector at Z_g = 0.")
    shape_note: str = Field(description="Why the printed vector can or cannot be held against the model.")
    table4_row: str | None = Field(description="Table 4 row whose predicted frequency is this row's.")
    table4_measured_hz: float | None = Field(description="Frequency measured on the paper's rig (Table 4).", json_schema_extra=unit("Hz"))
    model_error_vs_measured: float | None = Field(description="|model - measured| / measured, a fraction.", json_schema_extra=unit(""))
    paper_error_vs_measured: float | None = Field(description="The error Table 4 prints, a fraction.", json_schema_extra=unit(""))


def table3_rows(rig: RigParameters) -> list[Table3Row]:
    """The Table 3 comparison of ``rig`` as typed rows."""
    return [Table3Row.model_validate(r) for r in table3_comparison(rig)]


class ModalAnalysisResult(Result):
    model: Literal["paper", "two_dof"]
    dofs: list[str]
    configuration: Configuration
    modes: list[ModeOut]
    table3: list[Table3Row] | None = Field(None, description="Beside the paper's Table 3 (paper model only).")


def run(ctx: JobContext) -> JobOutput:
    p: ModalAnalysisParams = ctx.params
    ctx.progress(0.1, "solving the eigenproblem")
    result = modes(ctx.rig, model=p.model, Z_g=p.Z_g, X_g=p.X_g).to_dict()
    if p.model == "paper":  # beside the paper's Table 3 (and Table 4), at Table 3's Z_g = X_g = 0
        result["table3"] = table3_rows(ctx.rig)
    return JobOutput(result=ModalAnalysisResult.model_validate(result), message=f"{len(result.get('modes', []))} modes")


register(JobKind(
    name="modal_analysis",
    title="Modal analysis of the model",
    description="Natural frequencies (Hz), mass-normalised shapes and mode names of the rig's model at a centre-of-gravity position.",
    params=ModalAnalysisParams,
    result=ModalAnalysisResult,
    run=run,
    views=("modal_analysis",),
    needs_rig=True,
))
