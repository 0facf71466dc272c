"""``modal_analysis``: natural frequencies and mode shapes of a rig's model (eq. 13-18)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ddfs.jobs.context import JobContext, JobOutput
from ddfs.jobs.registry import JobKind, Params, register
from ddfs.science.dynamics import modes, table3_comparison


class ModalAnalysisParams(Params):
    model: Literal["paper", "two_dof"] = Field("paper", description="The paper's 5-DOF model, or the normal 2-DOF model (eq. 34-35).")
    Z_g: float | None = Field(None, description="Centre-of-gravity height, m (the rig's value when omitted).")
    X_g: float | None = Field(None, description="Centre-of-gravity offset along x, m (the rig's value when omitted).")


def run(ctx: JobContext) -> JobOutput:
    p: ModalAnalysisParams = ctx.params
    ctx.progress(0.1, "solving the eigenproblem")
    result = modes(ctx.rig, model=p.model, Z_g=p.Z_g, X_g=p.X_g).to_dict()
    if p.model == "paper":  # beside the paper's Table 3 (and Table 4), at Table 3's Z_g = X_g = 0
        result["table3"] = table3_comparison(ctx.rig)
    return JobOutput(result=result, message=f"{len(result.get('modes', []))} modes")


register(JobKind(
    name="modal_analysis",
    title="Modal analysis of the model",
    description="Natural frequencies (Hz), mass-normalised shapes and mode names of the rig's model at a centre-of-gravity position.",
    params=ModalAnalysisParams,
    run=run,
    needs_rig=True,
))
