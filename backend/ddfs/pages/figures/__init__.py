"""Figures and tables built on the server, one module per job kind or per view.

A job kind names its views (``JobKind.views``); :func:`views_of` imports each named module and
concatenates what their ``build(job)`` returns. :mod:`.mode_shape` is the rig page's animated
3-D mode view, :mod:`.spec` the shapes and helpers every view uses, :mod:`.summary` a view of
any result's plain fields.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from sqlalchemy.orm import Session

from ddfs.jobs.registry import JobKind, kinds
from ddfs.pages.figures.mode_shape import DISPLAY_AMPLITUDE, ModeShapeGeometry, mode_shape_figure, mode_shape_geometry
from ddfs.pages.figures.spec import ViewJob, Views
from ddfs.services import jobs as job_service
from ddfs.services import rigs as rig_service
from ddfs.services.errors import Conflict, NotFound

__all__ = ["DISPLAY_AMPLITUDE", "ModeShapeGeometry", "mode_shape_figure", "mode_shape_geometry", "view_module", "views_of",
           "job_views", "first_views", "ViewJob", "Views"]


def view_module(name: str) -> ModuleType:
    """The module of a view name: ``"friction_fit"`` is ``ddfs.pages.figures.friction_fit``; a
    dotted name is a lab's own module. It must define ``build(job) -> Views``."""
    module = importlib.import_module(name if "." in name else f"{__name__}.{name}")
    if not callable(getattr(module, "build", None)):
        raise TypeError(f"view module {module.__name__} has no build(job) function")
    return module


def views_of(kind: JobKind, job: ViewJob) -> Views:
    """Everything the kind's views build for ``job``, in the order the kind names them."""
    out = Views()
    for name in kind.views:
        out = out + view_module(name).build(job)
    return out


def job_views(*, session: Session, job_id: int) -> Views:
    """The views of a stored job (the figures endpoint, the job reports and the campaign page).

    Raises
    ------
    NotFound
        No such job.
    Conflict
        The job has not succeeded, or its stored result no longer matches its kind's model.
    """
    job = job_service.get(session=session, job_id=job_id)
    if job.status != "succeeded":
        raise Conflict(f"job {job_id} is {job.status}; figures are drawn from a succeeded job's result")
    result, problem = job_service.typed_result(job)
    if result is None:
        raise Conflict(f"job {job_id} has no result to draw: {problem}")
    rig = None
    if job.rig_id is not None:
        try:
            rig, _ = rig_service.parameters_of(session=session, rig_id=job.rig_id, revision=job.rig_revision)
        except NotFound:  # the revision is gone; the views do without it
            rig = None
    view = ViewJob(id=job.id, kind=job.kind, params=dict(job.params or {}), result=result, rig_id=job.rig_id,
                   dataset_ids=tuple(job.dataset_ids or ()), output_dataset_ids=tuple(job.output_dataset_ids or ()), rig=rig)
    return views_of(kinds()[job.kind], view)


def first_views(views: Views) -> dict:
    """``views`` as JSON for a page to draw at once: every figure a ``fold`` hides is sent without
    its data (``figure`` left out, ``deferred`` true), to be fetched whole when its fold is first
    opened. The campaign page embeds this: its first plot needs no fetch, and the 0.75 MB of a
    9-configuration modal_compare's folded FRF overlays, trends and MAC matrices wait for a click."""
    out = views.model_dump(mode="json")
    out["figures"] = [{k: v for k, v in f.items() if k != "figure"} | {"deferred": True} if f.get("fold") else f
                      for f in out.get("figures", [])]
    return out
