"""The dataset page's figures, one module per kind (or per view), built on the server.

A dataset kind names its views (``KindSpec.views`` in :mod:`ddfs.ingest.kinds`); each named
module here has ``build(data: DatasetData, request: ViewRequest) -> Views`` and draws from
what :class:`ddfs.services.dataset_data.DatasetData` reads (decimated series, whole channels).
``GET /api/v1/datasets/{id}/figures`` answers :func:`dataset_views`; the page embeds the first
answer and the one renderer (``frontend/static/js/views.js``) draws it and asks again for a zoom
or a pick (``Figure.refetch``).
"""

from __future__ import annotations

import importlib
from types import ModuleType

from sqlalchemy.orm import Session

from ddfs.ingest import KINDS
from ddfs.pages.figures.datasets.request import ViewRequest
from ddfs.pages.figures.spec import Views
from ddfs.services.dataset_data import DatasetData, dataset_data
from ddfs.services.errors import Invalid

__all__ = ["ViewRequest", "dataset_views", "views_for", "view_module"]


def view_module(name: str) -> ModuleType:
    """The module of a dataset view name (``"frf"`` is ``ddfs.pages.figures.datasets.frf``; a
    dotted name is a lab's own module); it must define ``build(data, request) -> Views``."""
    module = importlib.import_module(name if "." in name else f"{__name__}.{name}")
    if not callable(getattr(module, "build", None)):
        raise TypeError(f"dataset view module {module.__name__} has no build(data, request) function")
    return module


def views_for(data: DatasetData, request: ViewRequest) -> Views:
    """What the views of ``data``'s kind build, in the order the kind names them; with
    ``request.view`` only that figure (a 422 when no view of the kind draws it)."""
    spec = KINDS.get(data.kind)
    out = Views()
    for name in spec.views if spec else ("time_series",):
        out = out + view_module(name).build(data, request)
    if request.view is not None and not out.figures:
        raise Invalid(f"dataset {data.id} ({data.kind}) has no figure {request.view!r}")
    return out


def dataset_views(*, session: Session, dataset_id: int, request: ViewRequest) -> Views:
    """The figures of a stored dataset (NotFound when there is none)."""
    return views_for(dataset_data(session=session, dataset_id=dataset_id), request)
