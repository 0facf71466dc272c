"""Job kinds for the fault tests: ``test_slow`` takes as long as it is told, reports progress,
and appends one line per execution to a log file so the tests can count executions;
``test_nan`` returns NaN; ``test_bad_result`` returns a result its own model rejects;
``test_broken`` has a bug (a numpy broadcasting ValueError); ``test_refused`` is refused by
the science (its named InvalidInput); ``test_prepared`` says in which process its kind's
``prepare`` ran; ``test_study`` is a study of sleeping items that fans out on PostgreSQL.

Importing this module registers nothing. Servers and workers load them as a plugin
(``DDFS_JOB_PLUGINS=tests.jobs.slow_kind``); a test in this process takes the fixture
``test_kinds`` (tests/jobs/conftest.py), which registers them for that test alone, so that no
other test sees them in the registry, the kinds endpoint or the OpenAPI document.
"""

from __future__ import annotations

import os
import time
from contextlib import contextmanager
from typing import Iterator

import numpy as np
from pydantic import Field

from ddfs.jobs.context import JobContext, JobOutput
from ddfs.jobs.registry import REGISTRY, JobKind, Params, register
from ddfs.jobs.results import Result, unit
from ddfs.science.errors import InvalidInput


class SlowParams(Params):
    seconds: float = Field(1.0, ge=0, le=120)
    steps: int = Field(10, ge=1, le=1000)
    log_path: str | None = None
    hold_s: float = Field(0.0, ge=0, le=120, description="After the steps, reports 'holding' at once and sleeps this long.")
    release_path: str | None = Field(None, description="The hold ends early once this file exists.")


class SlowResult(Result):
    slept_s: float = Field(json_schema_extra=unit("s"))
    pid: int = Field(description="The process that ran the job (forked from its worker by the engines).")
    worker_pid: int = Field(description="Its parent: the worker that claimed and supervised it.")


def run(ctx: JobContext) -> JobOutput:
    p: SlowParams = ctx.params
    if p.log_path:
        with open(p.log_path, "a") as f:
            f.write(f"start {ctx.job_id} {os.getpid()}\n")
    for i in range(p.steps):
        time.sleep(p.seconds / p.steps)
        ctx.progress((i + 1) / p.steps, f"step {i + 1} of {p.steps}")
    if p.hold_s:  # a report right after another, then a long silent step
        ctx.progress(0.5, "holding")
        end = time.monotonic() + p.hold_s
        while time.monotonic() < end and not (p.release_path and os.path.exists(p.release_path)):
            time.sleep(0.05)
    return JobOutput(result={"slept_s": p.seconds, "pid": os.getpid(), "worker_pid": os.getppid()})


SLOW = JobKind(name="test_slow", title="Slow test job", description="Sleeps; for fault tests.", params=SlowParams,
               result=SlowResult, run=run, views=("summary",))


class NanParams(Params):
    pass


class NanResult(Result):
    undefined: float | None
    values: list[float | None]


def run_nan(ctx: JobContext) -> JobOutput:
    # An analysis may leave a value undefined (coherence at 0 Hz): NaN must reach the API as null.
    return JobOutput(result={"undefined": float("nan"), "values": [1.0, float("inf")]})


NAN = JobKind(name="test_nan", title="NaN test job", description="Returns NaN; for the JSON test.", params=NanParams,
              result=NanResult, run=run_nan, views=("summary",))


class BadResultParams(Params):
    pass


def run_bad_result(ctx: JobContext) -> JobOutput:
    # A kind whose code disagrees with its own result model: the runner must refuse to store it.
    return JobOutput(result={"slept_s": "a while", "pid": 1, "worker_pid": 1, "surprise": True})


BAD_RESULT = JobKind(name="test_bad_result", title="Bad result test job", description="Returns a result its model rejects.",
                     params=BadResultParams, result=SlowResult, run=run_bad_result, views=("summary",))

def run_broken(ctx: JobContext) -> JobOutput:
    # A bug inside a kind: numpy's broadcasting error is a ValueError, and not the user's fault.
    return JobOutput(result={"slept_s": float((np.ones(2) + np.ones(3)).sum()), "pid": os.getpid(), "worker_pid": os.getppid()})


def run_refused(ctx: JobContext) -> JobOutput:
    # The science core refusing its input on purpose.
    raise InvalidInput("distance_m must be > 0, got -1.0")


BROKEN = JobKind(name="test_broken", title="Broken test job", description="Has a bug (a broadcasting error).",
                 params=BadResultParams, result=SlowResult, run=run_broken, views=("summary",))
REFUSED = JobKind(name="test_refused", title="Refused test job", description="Its science refuses the input.",
                  params=BadResultParams, result=SlowResult, run=run_refused, views=("summary",))

#: The process in which ``test_prepared``'s prepare ran (None: not in this one), and how often.
PREPARED: dict[str, int | None] = {"pid": None, "calls": 0}


def prepare() -> None:
    PREPARED["pid"] = os.getpid()
    PREPARED["calls"] += 1


class PreparedResult(Result):
    pid: int = Field(description="The process that ran the job.")
    worker_pid: int = Field(description="Its parent, the worker.")
    prepared_pid: int | None = Field(description="The process whose state says the kind's prepare ran (inherited by fork).")
    prepare_calls: int = Field(description="How often prepare ran there.")


def run_prepared(ctx: JobContext) -> JobOutput:
    return JobOutput(result={"pid": os.getpid(), "worker_pid": os.getppid(), "prepared_pid": PREPARED["pid"],
                             "prepare_calls": PREPARED["calls"]})


PREPARED_KIND = JobKind(name="test_prepared", title="Prepared test job", description="Says where its prepare ran.",
                        params=BadResultParams, result=PreparedResult, run=run_prepared, views=("summary",), prepare=prepare)

class StudyParams(Params):
    items: int = Field(12, ge=1, le=1000)
    seconds: float = Field(0.05, ge=0, le=10, description="Each item's time.")
    bad_item: int | None = Field(None, description="The item whose run is refused (InvalidInput).")


class StudyResult(Result):
    squares: list[int] = Field(description="Each item's result: its square.")
    fanned_out: bool = Field(description="Whether the job had a ctx.fanout (the distributed engine).")


class SleepStudy:
    """A study whose items sleep (heartbeating meanwhile) and give their square: batches that
    last as long as a test needs, with a result known beforehand."""

    def __init__(self, p: StudyParams):
        self.p = p

    def run_items(self, items, *, workers, check):
        out = []
        for i in items:
            if i == self.p.bad_item:
                raise InvalidInput(f"item {i} is refused")
            end = time.monotonic() + self.p.seconds
            while time.monotonic() < end:
                time.sleep(0.01)
                check()
            out.append(i * i)
        return out


def run_study(ctx: JobContext) -> JobOutput:
    study, items = SleepStudy(ctx.params), list(range(ctx.params.items))
    if ctx.fanout is not None:  # one control period an item: DDFS_STUDY_BATCH_PERIODS items a batch
        squares = ctx.fanout.map(study, items, periods_per_item=1.0, progress=lambda d, n: ctx.progress(d / n, f"{d} of {n} batches"))
    else:
        squares = study.run_items(items, workers=None, check=lambda: None)
    return JobOutput(result={"squares": squares, "fanned_out": ctx.fanout is not None})


STUDY = JobKind(name="test_study", title="Study test job", description="A study of sleeping items; for the fan-out tests.",
                params=StudyParams, result=StudyResult, run=run_study, views=("summary",),
                study=lambda ctx: SleepStudy(ctx.params))

FAULT_KINDS = (SLOW, NAN, BAD_RESULT, BROKEN, REFUSED, PREPARED_KIND, STUDY)


def register_all() -> list[JobKind]:
    """Register the kinds not registered yet; returns those it registered."""
    added = [kind for kind in FAULT_KINDS if kind.name not in REGISTRY]
    for kind in added:
        register(kind)
    return added


@contextmanager
def registered() -> Iterator[None]:
    """The fault kinds registered in this process for the block, and removed after it."""
    added = register_all()
    try:
        yield
    finally:
        for kind in added:
            REGISTRY.pop(kind.name, None)
