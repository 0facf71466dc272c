"""Running one job: claim it, load its inputs, call its kind, store the outcome once.

The same function runs in the in-process pool of ``ddfs serve`` and in ``ddfs worker``
processes. It takes ids only and opens its own sessions (STYLE.md): nothing from a request
crosses into a job.
"""

from __future__ import annotations

import logging
import threading
import time
import traceback as tb
from dataclasses import dataclass

from pydantic import BaseModel
from sqlalchemy.exc import DBAPIError
from sqlalchemy.orm import Session, sessionmaker

from ddfs import __version__
from ddfs.jobs.context import InputDataset, JobCancelled, JobContext, JobInputError, JobOutput
from ddfs.jobs.registry import kinds
from ddfs.jobs.results import validate_result
from ddfs.science.jsonable import jsonable
from ddfs.science.rig import RigParameters, RigValidationError
from ddfs.storage import datasets as dataset_repo
from ddfs.storage import jobs as repo
from ddfs.storage import rigs as rig_repo
from ddfs.storage.database import session_scope
from ddfs.storage.models import Job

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


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


class _Heartbeat(threading.Thread):
    """Keeps ``heartbeat_at`` fresh from its own session while the job computes."""

    def __init__(self, factory: sessionmaker[Session], job_id: int, worker_id: str, attempt: int, period_s: float):
        super().__init__(daemon=True, name=f"heartbeat-{job_id}")
        self.factory, self.job_id, self.worker_id, self.attempt, self.period_s = factory, job_id, worker_id, attempt, period_s
        self.stop_event = threading.Event()
        self.lost = False
        self.cancel = False

    def run(self) -> None:
        while not self.stop_event.wait(self.period_s):
            try:
                with session_scope(self.factory, write=True) as s:
                    owned, cancel = repo.heartbeat(s, self.job_id, worker_id=self.worker_id, attempt=self.attempt)
                self.lost, self.cancel = not owned, cancel
            except DBAPIError as exc:  # database away for a moment: keep computing, beat later
                log.warning("heartbeat of job %s failed: %s", self.job_id, _one_line(exc))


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


def _retry_db(fn, *, what: str):
    """Call ``fn()``, retrying for up to STORE_RETRY_S while the database is unreachable: an
    outage of a few seconds must not fail a job that did nothing wrong."""
    deadline = time.monotonic() + STORE_RETRY_S
    delay = 0.5
    while True:
        try:
            return fn()
        except DBAPIError as exc:
            if time.monotonic() > deadline:
                log.error("%s: giving up: %s", what, _one_line(exc))
                raise
            log.warning("%s failed (%s); retrying", what, _one_line(exc))
            time.sleep(delay)
            delay = min(delay * 2, 5.0)


def _store_outcome(factory: sessionmaker[Session], job_id: int, worker_id: str, attempt: int, write) -> bool:
    """Run ``write(session)`` in one transaction (retried through an outage); False when the
    job was taken over by another worker and nothing was written."""

    def once() -> bool:
        with session_scope(factory, write=True) as s:
            if not write(s):
                raise JobLost()
        return True

    try:
        return _retry_db(once, what=f"storing the outcome of job {job_id}")
    except JobLost:
        log.warning("job %s attempt %s was taken over by another worker; its outcome is discarded", job_id, attempt)
        return False


def stall_after_s(heartbeat_s: float | None) -> float:
    """Seconds without a heartbeat after which a running job counts as abandoned."""
    return STALL_HEARTBEATS * (heartbeat_s or 5.0)


def execute_job(factory: sessionmaker[Session], job_id: int, *, worker_id: str, heartbeat_s: float | None = 5.0) -> RunOutcome:
    """Claim and run job ``job_id``. Safe to call for a job that is finished (``skipped``) or
    that another worker owns (``busy``): it then does nothing and says so."""
    stale_after = stall_after_s(heartbeat_s)
    with session_scope(factory, write=True) as s:
        attempt = repo.claim(s, job_id, worker_id=worker_id, stale_after_s=stale_after)
    if attempt is None:
        with session_scope(factory, write=True) as s:
            repo.settle_abandoned(s, stale_after_s=stale_after)
            job = repo.get(s, job_id)
            # Running with a fresh heartbeat: its owner may be alive, or may have died an
            # instant ago; the caller should ask again once the heartbeat is stale.
            busy = job is not None and job.status == "running"
        return RunOutcome(job_id, "busy" if busy else "skipped")

    beat = _Heartbeat(factory, job_id, worker_id, attempt, heartbeat_s) if heartbeat_s else None
    last_report = [0.0]

    def report(fraction: float, message: str) -> None:
        if beat is not None and beat.lost:
            raise JobLost()
        now = time.monotonic()
        if now - last_report[0] < PROGRESS_MIN_INTERVAL_S and fraction < 1.0:
            cancel = beat.cancel if beat is not None else False
        else:
            last_report[0] = now
            try:
                with session_scope(factory, write=True) as s:
                    owned, cancel = repo.set_progress(s, job_id, worker_id=worker_id, attempt=attempt, progress=fraction, message=message)
                if not owned:
                    raise JobLost()
            except DBAPIError as exc:
                log.warning("progress of job %s not stored: %s", job_id, _one_line(exc))
                cancel = beat.cancel if beat is not None else False
        if cancel:
            raise JobCancelled()

    def load():
        with session_scope(factory) as s:
            job = repo.get(s, job_id)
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

    if beat is not None:
        beat.start()
    try:
        kind, ctx, provenance = _retry_db(load, what=f"loading the inputs of job {job_id}")
        output: JobOutput = kind.run(ctx)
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
        return RunOutcome(job_id, "lost")
    except JobCancelled:
        ok = _store_outcome(factory, job_id, worker_id, attempt,
                            lambda s: repo.finish(s, job_id, worker_id=worker_id, attempt=attempt, status="cancelled", message="cancelled by request"))
        return RunOutcome(job_id, "cancelled" if ok else "lost")
    except Exception as exc:  # noqa: BLE001 - every failure is recorded on the job, none crashes the worker
        user_error = isinstance(exc, (JobInputError, ValueError))
        reason = str(exc) if isinstance(exc, JobInputError) else _one_line(exc)
        trace = None if isinstance(exc, JobInputError) else tb.format_exc()
        if not user_error:
            log.exception("job %s failed", job_id)
        ok = _store_outcome(factory, job_id, worker_id, attempt,
                            lambda s: repo.finish(s, job_id, worker_id=worker_id, attempt=attempt, status="failed", error=reason, traceback=trace, message=reason))
        return RunOutcome(job_id, "failed" if ok else "lost")
    finally:
        if beat is not None:
            beat.stop_event.set()

    result["provenance"] = provenance

    def write(s: Session) -> bool:
        new_ids = []
        for nd, channels in zip(output.datasets, encoded):
            ds = dataset_repo.create(
                s, kind=nd.kind, name=nd.name, fmt="derived", original_filename=nd.filename, original=None,
                original_sha256=None, measurement=nd.measurement, meta=dict(nd.meta), rig_id=provenance["rig_id"],
                tags=nd.tags, source_ids=nd.source_ids or tuple(provenance["dataset_ids"]), source_job_id=job_id,
                encoded=channels,
            )
            new_ids.append(ds.id)
        if new_ids:
            result["output_dataset_ids"] = new_ids
        return repo.finish(s, job_id, worker_id=worker_id, attempt=attempt, status="succeeded", result=result,
                           output_dataset_ids=new_ids, message=output.message or "done")

    return RunOutcome(job_id, "succeeded" if _store_outcome(factory, job_id, worker_id, attempt, write) else "lost")
