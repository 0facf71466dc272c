"""Rig repository: rigs and their parameter revisions."""

from __future__ import annotations

from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload

from ddfs.storage import revisions
from ddfs.storage.models import Dataset, Rig, RigRevision


def create(session: Session, *, name: str, parameters: dict[str, Any], description: str = "", note: str = "") -> Rig:
    rig = Rig(name=name, description=description, current_revision=1)
    rig.revisions.append(RigRevision(revision=1, parameters=parameters, note=note or "created"))
    session.add(rig)
    session.flush()
    return rig


def get(session: Session, rig_id: int) -> Rig | None:
    return session.get(Rig, rig_id, options=[selectinload(Rig.revisions)])


def get_by_name(session: Session, name: str) -> Rig | None:
    return session.scalar(select(Rig).where(Rig.name == name))


def list_page(session: Session, *, limit: int, offset: int) -> tuple[list[Rig], int]:
    total = session.scalar(select(func.count()).select_from(Rig)) or 0
    rows = session.scalars(
        select(Rig).options(selectinload(Rig.revisions)).order_by(Rig.id).limit(limit).offset(offset)
    ).all()
    return list(rows), total


def current_revision(rig: Rig) -> RigRevision:
    return revisions.current(rig)


def get_revision(session: Session, rig_id: int, revision: int) -> RigRevision | None:
    return session.scalar(select(RigRevision).where(RigRevision.rig_id == rig_id, RigRevision.revision == revision))


def add_revision(session: Session, rig: Rig, *, parameters: dict[str, Any], note: str = "") -> RigRevision:
    """Append a revision; never rewrites an old one."""
    return revisions.append(session, rig, RigRevision(parameters=parameters, note=note))


def dataset_count(session: Session, rig_id: int) -> int:
    return session.scalar(select(func.count()).select_from(Dataset).where(Dataset.rig_id == rig_id)) or 0


def delete(session: Session, rig: Rig) -> None:
    session.delete(rig)
    session.flush()
