from __future__ import annotations

from fastapi import APIRouter, Query, Response

from ddfs.api.deps import SessionDep
from ddfs.api.schemas import Page, RigCreate, RigOut, RigPatch, RigRevisionOut
from ddfs.science.rig import parameter_schema
from ddfs.services import rigs as service

router = APIRouter(prefix="/rigs", tags=["rigs"])


@router.get("/parameters")
def rig_parameter_schema() -> list[dict]:
    """Every rig parameter with its SI unit, description, group and whether it is required."""
    return parameter_schema()


@router.post("", status_code=201, response_model=RigOut)
def create_rig(body: RigCreate, session: SessionDep):
    rig = service.create(session=session, name=body.name, parameters=body.parameters, description=body.description)
    return service.rig_out(rig)


@router.post("/presets/paper", status_code=201, response_model=RigOut)
def create_paper_rig(session: SessionDep, name: str | None = Query(default=None, max_length=200)):
    """The rig of the paper (Tables 1-2 in SI, stiffness fitted to Table 3)."""
    return service.rig_out(service.create_paper_preset(session=session, name=name))


@router.get("", response_model=Page[RigOut])
def list_rigs(session: SessionDep, limit: int = Query(50, ge=1, le=500), offset: int = Query(0, ge=0)):
    from ddfs.storage import rigs as repo

    rows, total = repo.list_page(session, limit=limit, offset=offset)
    return {"items": [service.rig_out(r) for r in rows], "total": total, "limit": limit, "offset": offset}


@router.get("/{rig_id}", response_model=RigOut)
def get_rig(rig_id: int, session: SessionDep):
    return service.rig_out(service.get(session=session, rig_id=rig_id))


@router.patch("/{rig_id}", response_model=RigOut)
def patch_rig(rig_id: int, body: RigPatch, session: SessionDep):
    rig = service.patch(
        session=session, rig_id=rig_id, name=body.name, description=body.description, parameters=body.parameters, note=body.note
    )
    return service.rig_out(rig)


@router.delete("/{rig_id}", status_code=204)
def delete_rig(rig_id: int, session: SessionDep):
    service.delete(session=session, rig_id=rig_id)
    return Response(status_code=204)


@router.get("/{rig_id}/revisions", response_model=list[RigRevisionOut])
def rig_revisions(rig_id: int, session: SessionDep):
    rig = service.get(session=session, rig_id=rig_id)
    return [
        {"revision": r.revision, "parameters": r.parameters, "note": r.note, "created_at": r.created_at}
        for r in sorted(rig.revisions, key=lambda r: r.revision, reverse=True)
    ]
