"""Records whose every change is a new revision (a rig's parameters, a recipe's settings): the
owner holds ``revisions`` and ``current_revision``; old revisions are never rewritten."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session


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
