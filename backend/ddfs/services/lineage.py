"""Measured or derived: whether a job stands somewhere in a dataset's lineage.

A simulation's ``sync_error`` run has the columns of a measured one; taken as the bench, it
makes a comparison report the model against itself (relative error 1e-9 %). Every page marks a
dataset that a job made (or that was derived from one) as derived, in the same words, and the
comparison kinds (``JobKind.measured_inputs``) refuse it as their measured side.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

from sqlalchemy.orm import Session

from ddfs.services.errors import Invalid
from ddfs.storage import datasets as dataset_repo
from ddfs.storage import jobs as job_repo
from ddfs.storage.lineage import made_by_jobs

__all__ = ["Derivation", "derivations", "derived_text", "refuse_as_measured"]


@dataclass(frozen=True)
class Derivation:
    """``dataset_id`` is derived: job ``job_id`` (of kind ``job_kind``) made it, or made
    ``made_id``, one of its ancestors."""

    dataset_id: int
    made_id: int
    job_id: int
    job_kind: str | None

    def to_dict(self) -> dict[str, object]:
        return {"dataset_id": self.dataset_id, "made_id": self.made_id, "job_id": self.job_id, "job_kind": self.job_kind}


def derivations(*, session: Session, dataset_ids: Iterable[int]) -> dict[int, Derivation]:
    """The derived datasets among ``dataset_ids`` (absent: measured, i.e. uploaded)."""
    made = made_by_jobs(session, dataset_ids)
    kinds: dict[int, str | None] = {}
    for m in made.values():
        if m.job_id not in kinds:
            job = job_repo.get(session, m.job_id)
            kinds[m.job_id] = job.kind if job is not None else None
    return {i: Derivation(dataset_id=i, made_id=m.made_id, job_id=m.job_id, job_kind=kinds[m.job_id]) for i, m in made.items()}


def derived_text(d: Derivation) -> str:
    """How every page says it: ``made by job 41 (simulate)``, ``derived from dataset 57, made by job 41 (simulate)``."""
    by = f"job {d.job_id}" + (f" ({d.job_kind})" if d.job_kind else "")
    return f"made by {by}" if d.made_id == d.dataset_id else f"derived from dataset {d.made_id}, made by {by}"


def refuse_as_measured(*, session: Session, kind: str, dataset_ids: Sequence[int], job_ids: Sequence[int] = ()) -> None:
    """Raise :class:`Invalid` (422) when a dataset offered as the measured side of ``kind`` was
    made by a job, directly, through its sources, or as the input of a job in ``job_ids`` whose
    results the kind reads as measurements (modal_extract results for modal_compare).

    The message names the dataset and the job that made it.
    """
    offered = list(dict.fromkeys(dataset_ids))
    through: dict[int, int] = {}  # dataset -> the job of job_ids that read it
    for jid in job_ids:
        job = job_repo.get(session, jid)
        for ds_id in (job.dataset_ids or []) if job is not None else []:
            through.setdefault(int(ds_id), jid)
    found = derivations(session=session, dataset_ids=offered + [i for i in through if i not in offered])
    if not found:
        return
    problems, errors = [], []
    for ds_id, d in found.items():
        row = dataset_repo.get(session, ds_id)
        name = f"dataset {ds_id}" + (f" ({row.name})" if row is not None else "")
        via = f", the input of job {through[ds_id]}," if ds_id in through and ds_id not in offered else ""
        problems.append(f"{name}{via} is {derived_text(d)}")
        errors.append({"field": "dataset_ids" if ds_id in offered else "params", "message": f"dataset {ds_id} is {derived_text(d)}"})
    raise Invalid(f"{kind} compares the model with measurements, and a dataset a job made is not one: " + "; ".join(problems)
                  + ". Give uploaded measurements of the bench.", errors=errors)
