"""Rig use cases: create, change (as a new revision), delete, presets."""

from __future__ import annotations

import os
from typing import Any

from sqlalchemy.orm import Session

from ddfs.science.identification.updating import UpdateResult
from ddfs.science.presets import PRESET_FITS, PRESETS
from ddfs.science.rig import RigParameters
from ddfs.services.errors import Conflict, NotFound
from ddfs.services.named_records import existing, free_name, rename_and_describe
from ddfs.storage import rigs as repo
from ddfs.storage.computed import stored
from ddfs.storage.models import Rig


def merge_patch(target: dict[str, Any], patch: dict[str, Any]) -> dict[str, Any]:
    """RFC 7386 JSON merge patch: nested objects merge, ``None`` removes a key."""
    out = dict(target)
    for key, value in patch.items():
        if value is None:
            out.pop(key, None)
        elif isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge_patch(out[key], value)
        else:
            out[key] = value
    return out


def validated(parameters: dict[str, Any]) -> dict[str, Any]:
    """Validate through the science core's type and store its canonical SI form."""
    return RigParameters.from_dict(parameters).to_dict()


def rig_out(rig: Rig) -> dict[str, Any]:
    current = repo.current_revision(rig)
    return {
        "id": rig.id,
        "name": rig.name,
        "description": rig.description,
        "revision": rig.current_revision,
        "parameters": current.parameters,
        "created_at": rig.created_at,
        "updated_at": rig.updated_at,
    }


def list_page(*, session: Session, limit: int, offset: int) -> tuple[list[Rig], int]:
    return repo.list_page(session, limit=limit, offset=offset)


def dataset_count(*, session: Session, rig_id: int) -> int:
    """Datasets recorded on the rig."""
    return repo.dataset_count(session, rig_id)


def find(*, session: Session, rig_id: int) -> Rig | None:
    return repo.get(session, rig_id)


def get(*, session: Session, rig_id: int) -> Rig:
    return existing(session, repo.records, rig_id, what="rig")


def history(*, session: Session, rig_id: int) -> list[dict[str, Any]]:
    """Every revision of the rig, newest first."""
    return repo.history(get(session=session, rig_id=rig_id))


def parameters_of(*, session: Session, rig_id: int, revision: int | None = None) -> tuple[RigParameters, int]:
    """The science-core parameters of a rig at a revision (the current one by default)."""
    rig = get(session=session, rig_id=rig_id)
    number = revision or rig.current_revision
    rev = repo.get_revision(session, rig_id, number)
    if rev is None:
        raise NotFound(f"rig {rig_id} has no revision {number}")
    return RigParameters.from_dict(rev.parameters), number


def revision_of(*, session: Session, rig_id: int, revision: int) -> dict[str, Any]:
    """``{"revision", "parameters", "note", "created_at"}`` of one revision of a rig."""
    get(session=session, rig_id=rig_id)
    rev = repo.get_revision(session, rig_id, revision)
    if rev is None:
        raise NotFound(f"rig {rig_id} has no revision {revision}")
    return {"revision": rev.revision, "parameters": rev.parameters, "note": rev.note, "created_at": rev.created_at}


def create(*, session: Session, name: str, parameters: dict[str, Any], description: str = "", note: str = "") -> Rig:
    clean = validated(parameters)
    return repo.create(session, name=free_name(session, repo.records, name, what="rig"), parameters=clean,
                       description=description, note=note)


def patch(
    *, session: Session, rig_id: int, name: str | None, description: str | None, parameters: dict[str, Any] | None, note: str
) -> Rig:
    rig = rename_and_describe(session, repo.records, get(session=session, rig_id=rig_id), name=name,
                              description=description, what="rig")
    if parameters:
        current = repo.current_revision(rig).parameters
        merged = validated(merge_patch(current, parameters))
        if merged != current:
            repo.add_revision(session, rig, parameters=merged, note=note or "parameters changed")
    session.flush()
    return rig


def delete(*, session: Session, rig_id: int) -> None:
    rig = get(session=session, rig_id=rig_id)
    n = repo.dataset_count(session, rig_id)
    if n:
        raise Conflict(f"rig {rig_id} has {n} dataset(s); delete or move them first")
    repo.delete(session, rig)


_PRESET_NAMES = {"paper": "Paper rig (Tables 1-3)", "paper_nut_mass": "Paper rig, nut masses only (old reading)"}


def preset_parameters(preset: str, *, computed_dir: str | os.PathLike | None) -> RigParameters:
    """The rig of a preset of :data:`ddfs.science.presets.PRESETS` (a key of ``PRESET_FITS``):
    its fit computed once per process and, with ``computed_dir``, once per installation
    (:func:`ddfs.storage.computed.stored`)."""
    fit = stored(f"preset-fit-{preset}", PRESET_FITS[preset], expected=UpdateResult, folder=computed_dir)
    return fit.updated


def create_preset(*, session: Session, preset: str = "paper", name: str | None = None,
                  computed_dir: str | os.PathLike | None = None) -> Rig:
    """A named preset of :data:`ddfs.science.presets.PRESETS` as a new rig, under a free name
    (its fit kept in ``computed_dir``: :func:`preset_parameters`).

    Raises
    ------
    NotFound
        For a preset name that does not exist.
    Conflict
        When ``name`` is given and taken.
    """
    if preset not in PRESETS:
        raise NotFound(f"no preset {preset!r}; presets are {sorted(PRESETS)}")
    summary = PRESETS[preset][1]
    base = name or _PRESET_NAMES.get(preset, preset)
    candidate, n = base, 1
    while repo.get_by_name(session, candidate) is not None:
        if name:
            raise Conflict(f"a rig named {name!r} exists already")
        n += 1
        candidate = f"{base} #{n}"
    return create(
        session=session,
        name=candidate,
        parameters=preset_parameters(preset, computed_dir=computed_dir).to_dict(),
        description=f"Preset {preset!r} from the paper: {summary} (see docs/paper-notes.md).",
        note=f"{preset} preset",
    )


def create_paper_preset(*, session: Session, name: str | None = None, computed_dir: str | os.PathLike | None = None) -> Rig:
    """The paper's rig (the default ``paper`` preset: reflected rotor inertia), under a free name."""
    return create_preset(session=session, preset="paper", name=name, computed_dir=computed_dir)
