"""Import recipe repository: recipes and their settings' revisions."""

from __future__ import annotations

from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload

from ddfs.storage import revisions
from ddfs.storage.models import ImportRecipe, ImportRecipeRevision


def create(session: Session, *, name: str, settings: dict[str, Any], kind: str | None = None, description: str = "",
           note: str = "") -> ImportRecipe:
    recipe = ImportRecipe(name=name, description=description, kind=kind, current_revision=1)
    recipe.revisions.append(ImportRecipeRevision(revision=1, settings=settings, note=note or "created"))
    session.add(recipe)
    session.flush()
    return recipe


def get(session: Session, recipe_id: int) -> ImportRecipe | None:
    return session.get(ImportRecipe, recipe_id, options=[selectinload(ImportRecipe.revisions)])


def get_by_name(session: Session, name: str) -> ImportRecipe | None:
    return session.scalar(select(ImportRecipe).options(selectinload(ImportRecipe.revisions)).where(ImportRecipe.name == name))


def list_page(session: Session, *, limit: int, offset: int) -> tuple[list[ImportRecipe], int]:
    total = session.scalar(select(func.count()).select_from(ImportRecipe)) or 0
    rows = session.scalars(select(ImportRecipe).options(selectinload(ImportRecipe.revisions))
                           .order_by(ImportRecipe.name).limit(limit).offset(offset)).all()
    return list(rows), total


def current_revision(recipe: ImportRecipe) -> ImportRecipeRevision:
    return revisions.current(recipe)


def add_revision(session: Session, recipe: ImportRecipe, *, settings: dict[str, Any], note: str = "") -> ImportRecipeRevision:
    """Append a revision; never rewrites an old one."""
    return revisions.append(session, recipe, ImportRecipeRevision(settings=settings, note=note))


def delete(session: Session, recipe: ImportRecipe) -> None:
    session.delete(recipe)
    session.flush()
