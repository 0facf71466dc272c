"""Running one job: claim it, load its inputs, call its kind, store the outcome once.

The same function runs in the in-process pool of ``ddfs serve`` and in ``ddfs worker``
processes. It takes ids only and opens its own sessions (STYLE.md): nothing from a request
crosses into a job.

A job never holds the store: it is claimed in one short write transaction, reads its inputs
in one short read transaction, computes with no transaction open, and writes its result and
its outputs in one short write transaction at the end. On SQLite (one writer at a time, for
the whole database) anything longer made every other write wait, then fail.
"""

from __future__ import annotations

import logging
import threading
import time
import traceback as tb
from dataclasses import dataclass
from typing import Any, Callable

from pydantic import BaseModel
from sqlalchemy.exc import DBAPIError
from sqlalchemy.exc import TimeoutError as SQLAlchemyTimeoutError
from sqlalchemy.orm import Session, sessionmaker

from ddfs import __version__
from ddfs.jobs.context import InputDataset, JobCancelled, JobContext, JobInputError, JobOutput
from ddfs.jobs.registry import DEFAULT_TIME_LIMIT_S, TIME_LIMIT_PARAM, kinds
from ddfs.jobs.results import validate_result
from ddfs.science.errors import InvalidInput
from ddfs.science.jsonable import jsonable
from ddfs.science.rig import RigParameters, RigValidationError
from ddfs.storage import datasets as dataset_repo
from ddfs.storage import jobs as repo
from ddfs.storage import rigs as rig_repo
from ddfs.storage.database import SQLITE_BUSY_TIMEOUT_S, make_engine, make_session_factory, session_scope
from ddfs.storage.models import Job
from ddfs.settings import get_settings

log = logging.getLogger("ddfs.jobs")

# A job is stalled, and may be claimed again, after this many missed heartbeats.
STALL_HEARTBEATS = 4
PROGRESS_MIN_INTERVAL_S = 0.2
# How long a finished job keeps trying to store its outcome while the database is away.
STORE_RETRY_S = 60.0


class JobLost(Exception):
    """Another worker took the job over (ours was presumed dead); stop without writing."""


@dataclass(frozen=True)
class RunOutcome:
    job_id: int
    status: str  # succeeded | failed | cancelled | skipped | busy | lost


def one_line(exc: BaseException) -> str:
    """The exception's type and the first line of its message."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _load_inputs(session: Session, job: Job) -> tuple[list[InputDataset], RigParameters | None]:
    inputs = []
    for ds_id in job.dataset_ids:
        ds = dataset_repo.get(session, ds_id)
        if ds is None:
            raise JobInputError(f"input dataset {ds_id} no longer exists")
        inputs.append(InputDataset(id=ds.id, kind=ds.kind, name=ds.name, meta=dict(ds.meta or {}), measurement=dataset_repo.load_measurement(session, ds)))
    rig = None
    if job.rig_id is not None and job.rig_revision is not None:
        rev = rig_repo.get_revision(session, job.rig_id, job.rig_revision)
        if rev is None:
            raise JobInputError(f"rig {job.rig_id} revision {job.rig_revision} no longer exists")
        try:
            rig = RigParameters.from_dict(rev.parameters)
        except RigValidationError as exc:
            raise JobInputError(f"rig {job.rig_id} revision {job.rig_revision} is not valid: {exc}") from None
    return inputs, rig


def _load_rig_revisions(session: Session, job: Job, numbers) -> dict[int, RigParameters]:
    """Further revisions of the job's rig that a kind compares (``JobKind.rig_revisions``)."""
    out = {}
    for number in numbers or ():
        rev = rig_repo.get_revision(session, job.rig_id, number) if job.rig_id is not None else None
        if rev is None:
            raise JobInputError(f"rig {job.rig_id} has no revision {number}")
        try:
            out[number] = RigParameters.from_dict(rev.parameters)
        except RigValidationError as exc:
            raise JobInputError(f"rig {job.rig_id} revision {number} is not valid: {exc}") from None
    return out


def _load_job_results(session: Session, job_ids) -> dict[int, dict]:
    results = {}
    for jid in job_ids or ():
        other = repo.get(session, jid)
        if other is None or other.status != "succeeded":
            raise JobInputError(f"job {jid} has no result to use (it is {other.status if other else 'missing'})")
        results[jid] = other.result
    return results


def retry_db(fn, *, what: str):
    """Call ``fn()``, retrying for up to STORE_RETRY_S while the database is unreachable: an
    outage of a few seconds must not fail a job that did nothing wrong."""
    deadline = time.monotonic() + STORE_RETRY_S
    delay = 0.5
    while True:
        try:
            return fn()
        except DBAPIError as exc:
            if time.monotonic() > deadline:
                log.error("%s: giving up: %s", what, one_line(exc))
                raise
            log.warning("%s failed (%s); retrying", what, one_line(exc))
            time.sleep(delay)
            delay = min(delay * 2, 5.0)


def store_outcome(factory: sessionmaker[Session], job_id: int, worker_id: str, attempt: int, write) -> bool:
    """Run ``write(session)`` in one transaction (retried through an outage); False when the
    job was taken over by another worker and nothing was written."""

    def once() -> bool:
        with session_scope(factory, write=True) as s:
            if not write(s):
                raise JobLost()
        return True

    try:
        return retry_db(once, what=f"storing the outcome of job {job_id}")
    except JobLost:
        log.warning("job %s attempt %s was taken over by another worker; its outcome is discarded", job_id, attempt)
        return False


def finish_claimed(factory: sessionmaker[Session], claim: Claim, **outcome) -> bool:
    """Store a claimed job's end (``repo.finish``'s ``status``, ``message`` ...) through
    :func:`store_outcome`; False when another worker had taken the job."""
    c = claim
    return store_outcome(factory, c.job_id, c.worker_id, c.attempt,
                         lambda s: repo.finish(s, c.job_id, worker_id=c.worker_id, attempt=c.attempt, **outcome))


def stall_after_s(heartbeat_s: float | None) -> float:
    """Seconds without a heartbeat after which a running job counts as abandoned."""
    return STALL_HEARTBEATS * (heartbeat_s or 5.0)


@dataclass(frozen=True)
class Claim:
    """A job this worker owns: the attempt its writes are conditional on, and its time limit."""

    job_id: int
    worker_id: str
    attempt: int
    time_limit_s: float


def time_limit_of(kind, params: dict | None, *, ceiling_s: float) -> float:
    """The job's time limit, s: its ``time_limit_s`` parameter, else its kind's default, and
    never more than the administrator's ceiling (``DDFS_JOB_TIME_LIMIT_MAX_S``)."""
    asked = (params or {}).get(TIME_LIMIT_PARAM)
    default = kind.time_limit_s if kind is not None else DEFAULT_TIME_LIMIT_S
    return min(float(asked) if asked else default, ceiling_s)


def claim_job(factory: sessionmaker[Session], job_id: int, *, worker_id: str, heartbeat_s: float | None) -> Claim | RunOutcome:
    """Take job ``job_id`` in one short transaction. A job that is finished (``skipped``) or
    that another worker owns (``busy``) is not claimed: the outcome says which."""
    stale_after = stall_after_s(heartbeat_s)
    with session_scope(factory, write=True) as s:
        attempt = repo.claim(s, job_id, worker_id=worker_id, stale_after_s=stale_after)
        job = repo.get(s, job_id) if attempt is not None else None
        if job is not None:
            limit = time_limit_of(kinds().get(job.kind), job.params, ceiling_s=get_settings().job_time_limit_max_s)
            return Claim(job_id, worker_id, attempt, limit)
    with session_scope(factory, write=True) as s:
        repo.settle_abandoned(s, stale_after_s=stale_after)
        job = repo.get(s, job_id)
        # Running with a fresh heartbeat: its owner may be alive, or may have died an
        # instant ago; the caller should ask again once the heartbeat is stale.
        busy = job is not None and job.status == "running"
    return RunOutcome(job_id, "busy" if busy else "skipped")


class ProgressWriter:
    """``ctx.progress`` of a job run in the process that claimed it (no supervisor: tests).

    A report is written in its own short transaction, which also refreshes the heartbeat and
    reads a cancel request, at most one every :data:`PROGRESS_MIN_INTERVAL_S`. A report made
    sooner is kept (the latest only) and written once it is due by the writer's one thread
    (started at the first report kept), so that the last report before a long silent step is
    written too, as the supervisor writes the latest it reads (:mod:`ddfs.jobs.supervisor`); a
    throttle that dropped it left the row saying the report before for the whole step. A cancel
    or a takeover that thread finds is raised at the job's next report, where the job sees one,
    or returned by :meth:`close` when the job reports nothing more; so is anything else the thread
    meets (a bug there fails the job instead of silently ending the reports). :meth:`close` ends the
    thread before the job's row is made final: nothing is written after. Never report inside a
    write transaction of one's own: the thread's write would wait for it with the lock held.
    """

    def __init__(self, factory: sessionmaker[Session], claim: Claim):
        self.factory, self.claim = factory, claim
        self.written_s = -float("inf")
        self.kept: tuple[float, str] | None = None  # the latest report not written yet
        self.found: Exception | None = None  # what the thread met (JobCancelled, JobLost, a bug), raised here
        self.closed = False
        # Held for every write, so that the thread and the job's reports write one at a time and
        # in order, and close() waits for a write under way.
        self.cond = threading.Condition()
        self.thread: threading.Thread | None = None

    def __call__(self, fraction: float, message: str) -> None:
        with self.cond:
            if self.found is not None:
                raise self.found
            if time.monotonic() - self.written_s >= PROGRESS_MIN_INTERVAL_S:
                self.kept = None
                self._write(fraction, message)
                return
            self.kept = (fraction, message)
            if self.thread is None:
                self.thread = threading.Thread(target=self._write_kept, name=f"ddfs-progress-{self.claim.job_id}", daemon=True)
                self.thread.start()
            self.cond.notify()

    def close(self) -> Exception | None:
        """Write nothing more (a report kept is dropped: the job's end is written next), and
        return what the thread met since the job's last report (a cancel it found must end the
        job cancelled, not succeeded: :func:`run_claimed` raises it)."""
        with self.cond:
            self.closed, self.kept = True, None
            self.cond.notify()
        if self.thread is not None:
            self.thread.join()
        return self.found

    def _write_kept(self) -> None:
        """The thread: the report kept, once it is due, until :meth:`close`."""
        with self.cond:
            while not self.closed and self.found is None:
                wait_s = self.written_s + PROGRESS_MIN_INTERVAL_S - time.monotonic()
                if self.kept is None or wait_s > 0:
                    self.cond.wait(None if self.kept is None else wait_s)
                    continue
                (fraction, message), self.kept = self.kept, None
                try:
                    self._write(fraction, message)
                except Exception as exc:  # noqa: BLE001 - raised in the job's thread (__call__, close)
                    self.found = exc

    def _write(self, fraction: float, message: str) -> None:
        """One report written (the lock held); raises JobLost or JobCancelled."""
        c, self.written_s = self.claim, time.monotonic()
        try:
            with session_scope(self.factory, write=True) as s:
                owned, cancel = repo.set_progress(s, c.job_id, worker_id=c.worker_id, attempt=c.attempt, progress=fraction,
                                                  message=message)
        except (DBAPIError, SQLAlchemyTimeoutError) as exc:  # database away or busy for a moment, a pool timeout: keep computing
            log.warning("progress of job %s not stored: %s", c.job_id, one_line(exc))
            return
        if not owned:
            raise JobLost()
        if cancel:
            raise JobCancelled()


def load_context(factory: sessionmaker[Session], job_id: int, report) -> tuple:
    """The job's kind, context and provenance, read in one short read-only transaction (by the
    job's own process, and by a worker that runs a batch of its study: :mod:`ddfs.jobs.fanout`)."""
    with session_scope(factory) as s:
        job = repo.get(s, job_id)
        if job is None:
            raise JobInputError(f"job {job_id} no longer exists")
        kind = kinds().get(job.kind)
        if kind is None:
            raise JobInputError(f"unknown job kind {job.kind!r}")
        params = kind.params.model_validate(job.params)
        inputs, rig = _load_inputs(s, job)
        ctx = JobContext(job_id=job.id, kind=job.kind, params=params, datasets=inputs, rig=rig,
                         rig_id=job.rig_id, rig_revision=job.rig_revision, report=report,
                         job_results=_load_job_results(s, getattr(params, kind.job_inputs) if kind.job_inputs else ()),
                         rig_revisions=_load_rig_revisions(s, job, getattr(params, kind.rig_revisions) if kind.rig_revisions else ()))
        provenance = {"job_id": job.id, "kind": job.kind, "rig_id": job.rig_id, "rig_revision": job.rig_revision,
                      "dataset_ids": list(job.dataset_ids), "code_version": __version__}
        return kind, ctx, provenance


def is_bad_input(exc: BaseException) -> bool:
    """The errors that mean the job's input cannot be analysed (the user's to fix), not a bug:
    the job context's :class:`JobInputError` and the science core's :class:`InvalidInput`,
    both raised on purpose with a message naming the value. Any other exception (a
    ``ValueError`` from a broadcasting bug included) is an internal error."""
    return isinstance(exc, (JobInputError, InvalidInput))


#: Makes a job's ``ctx.fanout`` from its sessions and claim (the distributed engine's
#: :meth:`ddfs.jobs.fanout.FanOut.for_claim`); without one a job's studies run on its own cores.
FanOutMaker = Callable[[sessionmaker[Session], Claim], Any]


def _close_reports(report) -> Exception | None:
    """``report.close()`` where the reports have one (:class:`ProgressWriter`): what they met."""
    close = getattr(report, "close", None)
    return None if close is None else close()


def run_claimed(factory: sessionmaker[Session], claim: Claim, *, report, fanout: FanOutMaker | None = None) -> RunOutcome:
    """Run a claimed job here: read its inputs in one short read transaction, compute with no
    transaction open, and write its result and its output datasets (their channels, encoded
    before the transaction opens) in one short transaction at the end. ``report(fraction,
    message)`` is ``ctx.progress``, closed (its ``close()``, if it has one) once the kind's run
    has ended, before anything is stored; ``fanout`` makes ``ctx.fanout``."""
    c = claim

    try:
        kind, ctx, provenance = retry_db(lambda: load_context(factory, c.job_id, report), what=f"loading the inputs of job {c.job_id}")
        if fanout is not None:
            ctx.fanout = fanout(factory, c)
        # The reports end with the kind's run (one written after it could land after the job's
        # end); a cancel or a takeover they met ends the job so, whatever the run did, and
        # anything else they met fails a run that succeeded, never hides the run's own failure.
        try:
            output: JobOutput = kind.run(ctx)
        except Exception as exc:
            met = _close_reports(report)
            raise met if isinstance(met, (JobCancelled, JobLost)) else exc
        met = _close_reports(report)
        if met is not None:
            raise met
        # Plain JSON only (NaN/inf, an undefined coherence at 0 Hz say, become null, as the API
        # must send them), then the kind's own result model: a result that does not match it
        # is a bug in the kind, recorded on the job and never stored.
        raw = output.result.model_dump(mode="json") if isinstance(output.result, BaseModel) else dict(output.result)
        result = validate_result(kind.result, kind.name, jsonable(raw)).model_dump(mode="json")
        # The outputs are encoded (compressed, hashed, their overviews built) before the write
        # transaction opens, and stored as their channels alone: no CSV text of them, which cost
        # more than the simulation it came from (3.2 s for a 10 s run's 1.2 M values), with the
        # store's write lock held. The transaction only copies bytes in.
        encoded = [dataset_repo.encode_channels(nd.measurement) for nd in output.datasets]
    except JobLost:
        return RunOutcome(c.job_id, "lost")
    except JobCancelled:
        ok = finish_claimed(factory, c, status="cancelled", message="cancelled by request")
        return RunOutcome(c.job_id, "cancelled" if ok else "lost")
    except Exception as exc:  # noqa: BLE001 - every failure is recorded on the job, none crashes the worker
        if is_bad_input(exc):  # the message is for the user; the science's names its type
            reason, trace = (str(exc) if isinstance(exc, JobInputError) else one_line(exc)), None
        else:
            log.exception("job %s failed with an internal error", c.job_id)
            reason, trace = f"internal error: {one_line(exc)}", tb.format_exc()
        ok = finish_claimed(factory, c, status="failed", error=reason, traceback=trace, message=reason)
        return RunOutcome(c.job_id, "failed" if ok else "lost")

    result["provenance"] = provenance

    def write(s: Session) -> bool:
        new_ids = []
        for nd, channels in zip(output.datasets, encoded):
            ds = dataset_repo.create(
                s, kind=nd.kind, name=nd.name, fmt="derived", original_filename=nd.filename, original=None,
                original_sha256=None, measurement=nd.measurement, meta=dict(nd.meta), rig_id=provenance["rig_id"],
                tags=nd.tags, source_ids=nd.source_ids or tuple(provenance["dataset_ids"]), source_job_id=c.job_id,
                encoded=channels,
            )
            new_ids.append(ds.id)
        if new_ids:
            result["output_dataset_ids"] = new_ids
        return repo.finish(s, c.job_id, worker_id=c.worker_id, attempt=c.attempt, status="succeeded", result=result,
                           output_dataset_ids=new_ids, message=output.message or "done")

    ok = store_outcome(factory, c.job_id, c.worker_id, c.attempt, write)
    return RunOutcome(c.job_id, "succeeded" if ok else "lost")


def job_sessions(database_url: str, *, busy_timeout_s: float = SQLITE_BUSY_TIMEOUT_S) -> Callable[[], sessionmaker[Session]]:
    """The ``job_factory`` of :func:`execute_job` for ``database_url``: a job's own process,
    forked from its engine's, opens an engine of its own (it must not share its parent's
    connections). ``busy_timeout_s``: SQLite's wait for the write lock (unused on PostgreSQL)."""

    def job_factory() -> sessionmaker[Session]:
        return make_session_factory(make_engine(database_url, busy_timeout_s=busy_timeout_s))

    return job_factory


def execute_job(factory: sessionmaker[Session], job_id: int, *, worker_id: str, heartbeat_s: float | None = 5.0,
                job_factory: Callable[[], sessionmaker[Session]] | None = None, fanout: FanOutMaker | None = None) -> RunOutcome:
    """Claim and run job ``job_id``. Safe to call for a job that is finished (``skipped``) or
    that another worker owns (``busy``): it then does nothing and says so.

    With ``job_factory`` (the engines: the in-process pool, ``ddfs worker``) the job runs in a
    process of its own, forked from this one, which opens its sessions with ``job_factory()``;
    this process supervises it (:mod:`ddfs.jobs.supervisor`): the heartbeat every
    ``heartbeat_s``, progress, a cancel within :data:`~ddfs.jobs.supervisor.CANCEL_POLL_S`
    and the time limit, by ending the job's process. Without it (tests) the job runs here, and
    its progress reports are what see a cancel (:class:`ProgressWriter`). ``fanout``: see :func:`run_claimed`.
    """
    claim = claim_job(factory, job_id, worker_id=worker_id, heartbeat_s=heartbeat_s)
    if isinstance(claim, RunOutcome):
        return claim
    if job_factory is None:
        return run_claimed(factory, claim, report=ProgressWriter(factory, claim), fanout=fanout)
    from ddfs.jobs.supervisor import supervise

    return supervise(factory, claim, heartbeat_s=heartbeat_s or 5.0, job_factory=job_factory, fanout=fanout)
