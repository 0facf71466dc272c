"""Named records whose every change is a new revision (a rig's parameters, an import recipe's
settings): the record (:class:`~ddfs.storage.models.NamedRecord`) holds ``revisions`` and
``current_revision``; old revisions are never rewritten. :class:`NamedRevisions` is the one
repository both are kept through (:mod:`ddfs.storage.rigs`, :mod:`ddfs.storage.recipes`)."""

from __future__ import annotations

from typing import Any, Generic, TypeVar

from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload

R = TypeVar("R")  # the record model
V = TypeVar("V")  # its revision model


def current(owner: Any) -> Any:
    """The owner's revision numbered ``current_revision``."""
    for rev in owner.revisions:
        if rev.revision == owner.current_revision:
            return rev
    raise LookupError(f"{type(owner).__name__} {owner.id} has no revision {owner.current_revision}")


def append(session: Session, owner: Any, revision: Any) -> Any:
    """``revision`` (a new, unnumbered row) as the owner's next and current revision."""
    revision.revision = max(r.revision for r in owner.revisions) + 1
    owner.revisions.append(revision)
    owner.current_revision = revision.revision
    session.flush()
    return revision


class NamedRevisions(Generic[R, V]):
    """Create, read, list, revise and delete one model of named records with revisions.

    Parameters
    ----------
    record, revision : type
        The record model and its revision model (``record.revisions``, ``revision.<owner_key>``).
    content : str
        The revision's column that holds what is revised (``"parameters"``, ``"settings"``).
    owner_key : str
        The revision's column of the record's id (``"rig_id"``, ``"recipe_id"``).
    list_order : str
        The record column a page of them is ordered by.
    """

    def __init__(self, record: type[R], revision: type[V], *, content: str, owner_key: str, list_order: str = "id"):
        self.record, self.revision, self.content = record, revision, content
        self.owner_key, self.list_order = owner_key, list_order

    def create(self, session: Session, *, name: str, content: dict[str, Any], description: str = "", note: str = "",
               **fields: Any) -> R:
        """A new record at revision 1 (``fields``: the record's own further columns)."""
        record = self.record(name=name, description=description, current_revision=1, **fields)
        record.revisions.append(self.revision(revision=1, note=note or "created", **{self.content: content}))
        session.add(record)
        session.flush()
        return record

    def get(self, session: Session, record_id: int) -> R | None:
        return session.get(self.record, record_id, options=[selectinload(self.record.revisions)])

    def get_by_name(self, session: Session, name: str) -> R | None:
        return session.scalar(select(self.record).options(selectinload(self.record.revisions))
                              .where(self.record.name == name))

    def list_page(self, session: Session, *, limit: int, offset: int) -> tuple[list[R], int]:
        total = session.scalar(select(func.count()).select_from(self.record)) or 0
        rows = session.scalars(select(self.record).options(selectinload(self.record.revisions))
                               .order_by(getattr(self.record, self.list_order)).limit(limit).offset(offset)).all()
        return list(rows), total

    @staticmethod
    def current_revision(record: R) -> V:
        return current(record)

    def get_revision(self, session: Session, record_id: int, revision: int) -> V | None:
        return session.scalar(select(self.revision).where(getattr(self.revision, self.owner_key) == record_id,
                                                          self.revision.revision == revision))

    def add_revision(self, session: Session, record: R, *, content: dict[str, Any], note: str = "") -> V:
        """Append a revision; never rewrites an old one."""
        return append(session, record, self.revision(note=note, **{self.content: content}))

    def history(self, record: R) -> list[dict[str, Any]]:
        """Every revision, newest first: ``{"revision", <content>, "note", "created_at"}``."""
        return [{"revision": r.revision, self.content: getattr(r, self.content), "note": r.note, "created_at": r.created_at}
                for r in sorted(record.revisions, key=lambda r: r.revision, reverse=True)]

    @staticmethod
    def delete(session: Session, record: R) -> None:
        session.delete(record)
        session.flush()
