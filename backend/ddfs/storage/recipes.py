"""Import recipe repository: recipes and their settings' revisions (:class:`~ddfs.storage.revisions.NamedRevisions`)."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from ddfs.storage.models import ImportRecipe, ImportRecipeRevision
from ddfs.storage.revisions import NamedRevisions

records: NamedRevisions[ImportRecipe, ImportRecipeRevision] = NamedRevisions(
    ImportRecipe, ImportRecipeRevision, content="settings", owner_key="recipe_id", list_order="name")

get, get_by_name, list_page, get_revision = records.get, records.get_by_name, records.list_page, records.get_revision
current_revision, delete, history = records.current_revision, records.delete, records.history


def create(session: Session, *, name: str, settings: dict[str, Any], kind: str | None = None, description: str = "",
           note: str = "") -> ImportRecipe:
    return records.create(session, name=name, content=settings, description=description, note=note, kind=kind)


def add_revision(session: Session, recipe: ImportRecipe, *, settings: dict[str, Any], note: str = "") -> ImportRecipeRevision:
    """Append a revision; never rewrites an old one."""
    return records.add_revision(session, recipe, content=settings, note=note)
