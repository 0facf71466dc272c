"""Studies over several workers: the runs of a study cut into batches that any worker runs.

A study (a tuning's generations of gain sets, a pitch study's grid) is many independent
closed-loop runs. Under the embedded engine they go over the job's own cores
(:func:`ddfs.science.control.studies.run_parallel`). Under the distributed engine the job's
``ctx.fanout`` (:class:`FanOut`) cuts them into batches of about
``DDFS_STUDY_BATCH_PERIODS`` control periods (by default 50 runs of 2 s at 10 kHz, each about 2 ms of one core in
``bench/bench_fanout.py``: a run alone is too little to be worth a task of its own) and stores each as a
``study_batches`` row with a procrastinate task (``ddfs.run_batch``), so that every worker, on
any machine, can take some.

A batch is data, never a pickled closure: JSON ``items`` (gain sets, grid point indices) that
a worker runs on the study it rebuilds from the job's own stored parameters and inputs,
through the kind's ``study(ctx)`` (the same code the kind's ``run`` builds it with), once per
worker process and job (:func:`_study_of`). A run's result is the same wherever it ran (the
runs are deterministic and JSON keeps every float's digits), so a study's result does not
depend on which worker ran which batch.

The job's own process takes part (:meth:`FanOut.map`): while its batches are open it claims and
runs them itself, the last first (the workers take their tasks first to last), so that a study
completes with a single worker of concurrency 1, busy with the job itself; the task of a batch
the job ran is cancelled, and one a worker takes anyway finds its batch done and ends at once.
Each of its steps is one transaction (:meth:`FanOut._step`): it stores the batch it ran, reads
the states of all and claims the next; while the workers run the last ones it polls so every
:data:`POLL_S`.
A batch whose worker died is claimed again once its heartbeat is stale, by the job or by the
task that the stalled-task reaper queued again (:mod:`ddfs.jobs.queue`). When the job ends
(succeeded, failed, cancelled), its open batches are cancelled and their tasks with them, in
the transaction that ends it (:func:`ddfs.storage.jobs.finish`); a worker running one stops at
its next heartbeat (:data:`CHECK_S`). A batch that fails with an input error fails the job
with its message.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Callable, Protocol, Sequence

from sqlalchemy.exc import DBAPIError
from sqlalchemy.orm import Session, sessionmaker

from ddfs.jobs.context import JobCancelled, JobInputError
from ddfs.jobs.runner import Claim, JobLost, is_bad_input, load_context, one_line, retry_db, stall_after_s
from ddfs.settings import get_settings
from ddfs.storage import batches as repo
from ddfs.storage.database import session_scope

log = logging.getLogger("ddfs.jobs")

#: How often a running batch beats and looks whether it should stop, s.
CHECK_S = 0.5
#: How often the job's process looks at its batches while workers run them, s.
POLL_S = 0.05
#: Studies a worker process keeps built (by job id), for the next batches of the same jobs.
STUDIES_KEPT = 2


class Study(Protocol):
    """What a kind's ``study(ctx)`` returns: runs a batch's items."""

    def run_items(self, items: list, *, workers: int | None, check: Callable[[], None]) -> list:
        """One JSON-able result per item, in order, computed on ``workers`` threads (None: the
        cores); ``check()`` between runs (it raises to stop the batch)."""


class BatchFailed(RuntimeError):
    """A batch of the study failed with an internal error (a bug, said with the batch)."""


class _Stop(Exception):
    """The batch is no longer this worker's, or its job has ended or is being cancelled."""


class _Beat:
    """``check`` of a running batch: every :data:`CHECK_S` its heartbeat, which fails (raising
    :class:`_Stop`) once the batch is not its runner's any more, then ``between()``."""

    def __init__(self, factory: sessionmaker[Session], batch_id: int, worker_id: str, attempt: int,
                 between: Callable[[], None] | None = None):
        self.factory, self.batch_id, self.worker_id, self.attempt = factory, batch_id, worker_id, attempt
        self.between = between
        self.at = time.monotonic()

    def __call__(self) -> None:
        if time.monotonic() - self.at < CHECK_S:
            return
        self.at = time.monotonic()
        try:
            with session_scope(self.factory, write=True) as s:
                mine = repo.beat(s, self.batch_id, worker_id=self.worker_id, attempt=self.attempt)
        except DBAPIError as exc:  # database away for a moment: keep computing
            log.warning("batch %s: heartbeat not stored: %s", self.batch_id, one_line(exc))
            return
        if not mine:
            raise _Stop()
        if self.between is not None:
            self.between()


@dataclass(frozen=True)
class _Ran:
    """A batch run to its end: its result, or its error, to store while its claim holds."""

    batch_id: int
    attempt: int
    result: list | None
    error: str | None = None
    input_error: bool = False


def _run_claimed(factory: sessionmaker[Session], claimed: repo.Claimed, compute: Callable[[Callable[[], None]], list], *,
                 worker_id: str, between: Callable[[], None] | None = None) -> _Ran | None:
    """Run a claimed batch (``compute(check)``): its result or its error (:func:`_store` stores
    it), or None when it was stopped (no longer this worker's). ``between()`` at each heartbeat
    (the job's own process reports its study's progress there); a :class:`JobCancelled` or
    :class:`JobLost` it raises ends the batch and goes on up, the job's end, not the batch's
    failure (the transaction that ends the job cancels the batch; a lost job's new owner claims it
    again once its heartbeat is stale)."""
    c = claimed
    try:
        return _Ran(c.batch_id, c.attempt, compute(_Beat(factory, c.batch_id, worker_id, c.attempt, between)))
    except _Stop:
        return None
    except (JobCancelled, JobLost):
        raise
    except Exception as exc:  # noqa: BLE001 - recorded on the batch; the job fails with it
        if is_bad_input(exc):
            return _Ran(c.batch_id, c.attempt, None, str(exc) if isinstance(exc, JobInputError) else one_line(exc), True)
        log.exception("batch %s failed with an internal error", c.batch_id)
        return _Ran(c.batch_id, c.attempt, None, f"internal error: {one_line(exc)}")


def _store(session: Session, ran: _Ran, worker_id: str) -> bool:
    """Store a batch's result or error if ``worker_id`` still owns its attempt."""
    return repo.finish(session, ran.batch_id, worker_id=worker_id, attempt=ran.attempt, result=ran.result, error=ran.error,
                       input_error=ran.input_error)


@dataclass(frozen=True)
class _Step:
    """What one transaction of the job's own process saw: the batches' states, the batch it
    claimed (None: none left to claim), their results once all are done."""

    rows: list
    claimed: repo.Claimed | None
    results: list | None


class FanOut:
    """``ctx.fanout`` of a job run by the distributed engine (module docstring)."""

    def __init__(self, factory: sessionmaker[Session], *, job_id: int, worker_id: str, heartbeat_s: float,
                 batch_periods: float, threads: int | None):
        self.factory, self.job_id, self.worker_id = factory, job_id, worker_id
        self.stale_after_s = stall_after_s(heartbeat_s)
        self.batch_periods, self.threads = batch_periods, threads
        self.next_seq = 0  # batches of one job are numbered over all its maps, in the order the study asks

    @classmethod
    def for_claim(cls, factory: sessionmaker[Session], claim: Claim, *, heartbeat_s: float) -> "FanOut":
        """The :data:`~ddfs.jobs.runner.FanOutMaker` of ``ddfs worker``: the batch size and threads
        of the settings (``DDFS_STUDY_BATCH_PERIODS``, ``DDFS_STUDY_THREADS``)."""
        settings = get_settings()
        return cls(factory, job_id=claim.job_id, worker_id=claim.worker_id, heartbeat_s=heartbeat_s,
                   batch_periods=settings.study_batch_periods, threads=settings.study_threads or None)

    def map(self, study: Study, items: Sequence, *, periods_per_item: float,
            progress: Callable[[int, int], None] | None = None) -> list:
        """``study.run_items(items)`` over the workers: one result per item, in order.

        ``periods_per_item``: the control periods of an item's runs, which size the batches;
        ``progress(batches done, batches)`` as they complete. A study of one batch runs here.
        Raises :class:`~ddfs.jobs.context.JobInputError` with a batch's input error,
        :class:`BatchFailed` with an internal one.
        """
        items = list(items)
        per_batch = max(1, int(self.batch_periods // max(periods_per_item, 1.0)))
        batches = [items[i:i + per_batch] for i in range(0, len(items), per_batch)]
        if len(batches) <= 1:
            return study.run_items(items, workers=self.threads, check=lambda: None)

        def plan() -> list[int]:
            with session_scope(self.factory, write=True) as s:
                return repo.plan(s, job_id=self.job_id, first_seq=self.next_seq, batches=batches)

        ids = retry_db(plan, what=f"planning the batches of job {self.job_id}")
        self.next_seq += len(batches)
        said = -1  # the batches done last passed to progress

        def report(done: int) -> None:
            # Said when it changes only: the latest report is written whether it is the job's
            # supervisor or its ProgressWriter that writes it (ddfs.jobs.runner).
            nonlocal said
            if progress is not None and done != said:
                progress(done, len(ids))
                said = done

        def between() -> None:
            # While this process runs a batch of its own, the workers' batches still count. A
            # database away for a moment costs this report only, as it costs the heartbeat.
            try:
                with session_scope(self.factory) as s:
                    done = sum(r.status == "done" for r in repo.states(s, ids))
            except DBAPIError as exc:
                log.warning("job %s: the batches done not read for its progress: %s", self.job_id, one_line(exc))
                return
            report(done)

        ran = None  # the batch this process ran last, stored by the next step
        while True:
            step = retry_db(lambda: self._step(ids, ran), what=f"the batches of job {self.job_id}")
            done = _done(step.rows)
            report(done)
            if step.results is not None:
                return step.results
            ran = None
            if step.claimed is None:
                time.sleep(POLL_S)
                continue
            mine = step.claimed.items
            ran = _run_claimed(self.factory, step.claimed, lambda check: study.run_items(mine, workers=self.threads, check=check),
                               worker_id=self.worker_id, between=between)

    def _step(self, ids: list[int], ran: _Ran | None) -> _Step:
        """One transaction: store the batch run here last (``ran``), read every batch's state and
        claim the next one, or read the results once all are done: one transaction a batch, where
        there were three (the states, the claim, the result; docs/controller-tuning.md)."""
        with session_scope(self.factory, write=True) as s:
            if ran is not None:
                _store(s, ran, self.worker_id)
            rows = repo.states(s, ids)
            if any(r.status != "done" for r in rows):
                ended = any(r.status in ("failed", "cancelled") for r in rows)  # raised by _done, once committed
                claimed = None if ended else repo.claim_next(s, ids, worker_id=self.worker_id, stale_after_s=self.stale_after_s)
                return _Step(rows, claimed, None)
            return _Step(rows, None, [r for batch in repo.results(s, ids) for r in batch])


def _done(rows: list) -> int:
    """The batches done of ``rows`` (:func:`repo.states`); raises the job's end with the first
    batch that failed, or :class:`JobCancelled` when they were cancelled (the job has ended)."""
    for r in rows:
        if r.status == "failed":
            if r.input_error:
                raise JobInputError(r.error)
            raise BatchFailed(f"batch {r.seq} of the study: {r.error}")
        if r.status == "cancelled":  # the job has ended (its supervisor ends this process)
            raise JobCancelled()
    return sum(r.status == "done" for r in rows)


_studies: OrderedDict[int, Any] = OrderedDict()
# A worker of concurrency > 1 runs batches on several threads. _studies_lock guards the two
# dicts only, never a build: a study is loaded and built under its own job's lock, so that the
# batches of one job wait for its study once and another job's batches do not wait for it.
_studies_lock = threading.Lock()
_building: dict[int, threading.Lock] = {}


def _no_progress(fraction: float, message: str) -> None:
    """A batch's rebuilt context reports nothing: its job's own process does."""


def _kept_study(job_id: int) -> Study | None:
    with _studies_lock:
        study = _studies.get(job_id)
        if study is not None:
            _studies.move_to_end(job_id)
        return study


def _study_of(factory: sessionmaker[Session], job_id: int) -> Study:
    """The study of job ``job_id``, rebuilt from its stored parameters and inputs through its
    kind's ``study(ctx)``, once per worker process (the last :data:`STUDIES_KEPT` jobs')."""
    study = _kept_study(job_id)
    if study is not None:
        return study
    with _studies_lock:
        building = _building.setdefault(job_id, threading.Lock())
    try:
        with building:
            study = _kept_study(job_id)  # built by another thread while this one waited
            if study is not None:
                return study
            kind, ctx, _ = retry_db(lambda: load_context(factory, job_id, _no_progress),
                                    what=f"loading the inputs of job {job_id}")
            if kind.study is None:
                raise RuntimeError(f"job kind {kind.name} has no study to run a batch of")
            study = kind.study(ctx)
            with _studies_lock:
                _studies[job_id] = study
                while len(_studies) > STUDIES_KEPT:
                    _studies.popitem(last=False)
            return study
    finally:
        with _studies_lock:
            if _building.get(job_id) is building:
                del _building[job_id]


def run_batch(factory: sessionmaker[Session], batch_id: int, *, worker_id: str, heartbeat_s: float) -> str:
    """The task ``ddfs.run_batch`` of ``ddfs worker``: claim batch ``batch_id`` and run it.

    Returns what happened: ``done``, ``failed`` (stored on the batch; the job fails with it),
    ``stopped`` (its job ended meanwhile) or ``skipped``: the batch was done, cancelled, or
    another worker runs it (should that one die, the job's own process or this task, queued
    again by the reaper, claims it once its heartbeat is stale)."""

    def claim() -> repo.Claimed | None:
        with session_scope(factory, write=True) as s:
            return repo.claim(s, batch_id, worker_id=worker_id, stale_after_s=stall_after_s(heartbeat_s))

    claimed = retry_db(claim, what=f"claiming batch {batch_id}")
    if claimed is None:
        return "skipped"
    threads = get_settings().study_threads or None
    # the study is rebuilt inside the batch's run: should that fail, the batch (and the job) says why
    ran = _run_claimed(factory, claimed, lambda check: _study_of(factory, claimed.job_id).run_items(
        claimed.items, workers=threads, check=check), worker_id=worker_id)
    if ran is None:
        return "stopped"

    def store() -> bool:
        with session_scope(factory, write=True) as s:
            return _store(s, ran, worker_id)

    if not retry_db(store, what=f"storing batch {batch_id}"):
        return "stopped"
    return "failed" if ran.error is not None else "done"
