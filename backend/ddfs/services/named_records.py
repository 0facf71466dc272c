"""The use cases rigs and import recipes share as named records with revisions
(:class:`~ddfs.storage.revisions.NamedRevisions`): a name that must be free, a rename and a new
description, and the revision history."""

from __future__ import annotations

from typing import Any, TypeVar

from sqlalchemy.orm import Session

from ddfs.services.errors import Conflict, found
from ddfs.storage.revisions import NamedRevisions

R = TypeVar("R")


def free_name(session: Session, records: NamedRevisions, name: str, *, what: str) -> str:
    """``name``, when no ``what`` (a rig, a recipe) has it yet; a 409 naming it otherwise."""
    if records.get_by_name(session, name) is not None:
        raise Conflict(f"a {what} named {name!r} exists already")
    return name


def existing(session: Session, records: NamedRevisions, record_id: int, *, what: str) -> Any:
    """The record with this id; a 404 naming it otherwise."""
    return found(records.get(session, record_id), what, record_id)


def rename_and_describe(session: Session, records: NamedRevisions, record: R, *, name: str | None,
                        description: str | None, what: str) -> R:
    """A new name (free, unless it is the record's own) and description, where given."""
    if name is not None and name != record.name:
        record.name = free_name(session, records, name, what=what)
    if description is not None:
        record.description = description
    return record
