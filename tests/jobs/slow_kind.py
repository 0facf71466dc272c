"""A job kind for the fault tests: it takes as long as it is told, reports progress, and
appends one line per execution to a log file so the tests can count executions.

Loaded into servers and workers through ``DDFS_JOB_PLUGINS=tests.jobs.slow_kind``.
"""

from __future__ import annotations

import os
import time

from pydantic import Field

from ddfs.jobs.context import JobContext, JobOutput
from ddfs.jobs.registry import REGISTRY, JobKind, Params, register


class SlowParams(Params):
    seconds: float = Field(1.0, ge=0, le=120)
    steps: int = Field(10, ge=1, le=1000)
    log_path: str | None = None


def run(ctx: JobContext) -> JobOutput:
    p: SlowParams = ctx.params
    if p.log_path:
        with open(p.log_path, "a") as f:
            f.write(f"start {ctx.job_id} {os.getpid()}\n")
    for i in range(p.steps):
        time.sleep(p.seconds / p.steps)
        ctx.progress((i + 1) / p.steps, f"step {i + 1} of {p.steps}")
    return JobOutput(result={"slept_s": p.seconds, "pid": os.getpid()})


if "test_slow" not in REGISTRY:
    register(JobKind(name="test_slow", title="Slow test job", description="Sleeps; for fault tests.", params=SlowParams, run=run))


class NanParams(Params):
    pass


def run_nan(ctx: JobContext) -> JobOutput:
    # An analysis may leave a value undefined (coherence at 0 Hz): NaN must reach the API as null.
    return JobOutput(result={"undefined": float("nan"), "values": [1.0, float("inf")]})


if "test_nan" not in REGISTRY:
    register(JobKind(name="test_nan", title="NaN test job", description="Returns NaN; for the JSON test.", params=NanParams, run=run_nan))
