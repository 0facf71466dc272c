"""Rig repository: rigs and their parameter revisions (:class:`~ddfs.storage.revisions.NamedRevisions`)."""

from __future__ import annotations

from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ddfs.storage.models import Dataset, Rig, RigRevision
from ddfs.storage.revisions import NamedRevisions

records: NamedRevisions[Rig, RigRevision] = NamedRevisions(Rig, RigRevision, content="parameters", owner_key="rig_id")

get, get_by_name, list_page, get_revision = records.get, records.get_by_name, records.list_page, records.get_revision
current_revision, delete, history = records.current_revision, records.delete, records.history


def create(session: Session, *, name: str, parameters: dict[str, Any], description: str = "", note: str = "") -> Rig:
    return records.create(session, name=name, content=parameters, description=description, note=note)


def add_revision(session: Session, rig: Rig, *, parameters: dict[str, Any], note: str = "") -> RigRevision:
    """Append a revision; never rewrites an old one."""
    return records.add_revision(session, rig, content=parameters, note=note)


def dataset_count(session: Session, rig_id: int) -> int:
    return session.scalar(select(func.count()).select_from(Dataset).where(Dataset.rig_id == rig_id)) or 0
