from __future__ import annotations

import asyncio
import json
from typing import Annotated, Any

from fastapi import APIRouter, Header, Query, Request
from fastapi.responses import StreamingResponse
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool

from ddfs.api.deps import SessionDep, SettingsDep
from ddfs.api.idempotency import replay_or_run
from ddfs.api.schemas import MAX_DB_ID, DbId, IdPath, Page
from ddfs.jobs.registry import kinds
from ddfs.science.jsonable import jsonable
from ddfs.services import jobs as service
from ddfs.storage import jobs as repo

router = APIRouter(prefix="/jobs", tags=["jobs"])

EVENT_POLL_S = 0.5
EVENT_MAX_S = 3600.0


class JobSubmit(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: str
    rig_id: DbId | None = None
    dataset_ids: list[DbId] = Field(default_factory=list, max_length=1000)
    params: dict[str, Any] = Field(default_factory=dict)


def _encode(job) -> dict:
    # jsonable: datetimes to ISO text, and any NaN in a stored result to null (strict JSON).
    return jsonable(service.job_out(job))


@router.get("/kinds")
def job_kinds() -> list[dict]:
    """Every job kind with its input dataset kinds and its parameters' JSON Schema (SI units)."""
    return [k.to_dict() for k in kinds().values()]


@router.post("", status_code=202)
def submit_job(body: JobSubmit, request: Request, session: SessionDep, settings: SettingsDep,
               idempotency_key: Annotated[str | None, Header(max_length=200)] = None):
    def run():
        job = service.submit(session=session, kind=body.kind, rig_id=body.rig_id, dataset_ids=body.dataset_ids,
                             params=body.params, backend=settings.effective_job_backend)
        return _encode(job)

    response = replay_or_run(session=session, scope="jobs.submit", key=idempotency_key, status_code=202, run=run)
    session.commit()  # before the engine is woken, so that it sees the row
    engine = getattr(request.app.state, "job_engine", None)
    if engine is not None:
        engine.notify()
    return response


@router.get("", response_model=Page[dict])
def list_jobs(session: SessionDep, status: str | None = None, kind: str | None = None, rig_id: int | None = Query(None, ge=1, le=MAX_DB_ID),
              limit: int = Query(50, ge=1, le=500), offset: int = Query(0, ge=0, le=MAX_DB_ID)):
    if status is not None and status not in repo.STATUSES:
        from ddfs.services.errors import Invalid

        raise Invalid(f"status must be one of {', '.join(repo.STATUSES)}, got {status!r}")
    rows, total = repo.list_page(session, repo.JobFilter(status=status, kind=kind, rig_id=rig_id), limit=limit, offset=offset)
    return {"items": [_encode(j) for j in rows], "total": total, "limit": limit, "offset": offset}


@router.get("/{job_id}")
def get_job(job_id: IdPath, session: SessionDep):
    return _encode(service.get(session=session, job_id=job_id))


@router.post("/{job_id}/cancel")
def cancel_job(job_id: IdPath, session: SessionDep):
    return _encode(service.cancel(session=session, job_id=job_id))


@router.post("/{job_id}/apply")
def apply_job(job_id: IdPath, session: SessionDep):
    """Apply a model_update result: its fitted parameters become a new rig revision."""
    job, revision = service.apply_model_update(session=session, job_id=job_id)
    return {"job_id": job.id, "rig_id": job.rig_id, "revision": revision}


@router.get("/{job_id}/events")
async def job_events(job_id: IdPath, request: Request):
    """Server-sent events: ``update`` with the job on every change, ``end`` at a terminal status."""
    factory = request.app.state.session_factory

    def fetch():
        with factory() as s:
            job = repo.get(s, job_id)
            return None if job is None else _encode(job)

    first = await run_in_threadpool(fetch)
    if first is None:
        from ddfs.services.errors import NotFound

        raise NotFound(f"no job with id {job_id}")

    async def stream():
        last, current, waited = None, first, 0.0
        while True:
            if current != last:
                yield f"event: update\ndata: {json.dumps(current)}\n\n"
                last = current
            if current["status"] in repo.TERMINAL:
                yield f"event: end\ndata: {json.dumps({'status': current['status']})}\n\n"
                return
            if await request.is_disconnected() or waited > EVENT_MAX_S:
                return
            await asyncio.sleep(EVENT_POLL_S)
            waited += EVENT_POLL_S
            current = await run_in_threadpool(fetch) or current

    return StreamingResponse(stream(), media_type="text/event-stream", headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})
