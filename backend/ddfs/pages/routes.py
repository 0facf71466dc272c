"""Page routes: each renders a Jinja2 template from ``frontend/templates``.

The pages render what a reader needs at first paint (names, metadata, parameter forms) from the
services; everything interactive (filters, uploads, plots, jobs) is done by the ES modules in
``frontend/static/js`` against the public REST API under ``/api/v1``, the one scripts use.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Iterator

from fastapi import APIRouter, Depends, Query, Request
from fastapi import Path as PathParam
from fastapi.responses import HTMLResponse
from fastapi.templating import Jinja2Templates
from sqlalchemy.orm import Session

from ddfs import __version__
from ddfs.ingest import ACCEPTED, KINDS
from ddfs.pages import figures
from ddfs.pages.figures.datasets import ViewRequest, dataset_views
from ddfs.pages.figures.spec import Views
from ddfs.pages.figures.rig_sweeps import sweep_views
from ddfs.pages.figures.rig_tables import modes_views, revision_diff_views
from ddfs.pages.figures.table3 import table3_table
from ddfs.pages.theme import COLOURS
from ddfs.science.rig import parameter_schema
from ddfs.services import datasets as dataset_service
from ddfs.services import dynamics as dynamics_service
from ddfs.services import jobs as job_service
from ddfs.services import lineage
from ddfs.services import rig_sweeps as sweep_service
from ddfs.services import rigs as rig_service
from ddfs.services.errors import Invalid, NotFound
from ddfs.services.store import MAX_DB_ID

PageId = Annotated[int, PathParam(ge=1, le=MAX_DB_ID)]

FRONTEND = Path(__file__).resolve().parents[3] / "frontend"
TEMPLATES = FRONTEND / "templates"
RECENT = 8

templates = Jinja2Templates(directory=str(TEMPLATES))
templates.env.globals.update(version=__version__, colours=dict(COLOURS), accepted_formats=ACCEPTED)

router = APIRouter(include_in_schema=False)
#: Pages anyone may open: the sign-in page (the data pages are guarded where they are mounted).
public_router = APIRouter(include_in_schema=False)


def _session(request: Request) -> Iterator[Session]:
    """A read-only session per page (pages never write: writes go through the REST API)."""
    session: Session = request.app.state.session_factory()
    try:
        yield session
    finally:
        session.rollback()
        session.close()


PageSession = Annotated[Session, Depends(_session)]


def can_write(request: Request) -> bool:
    """Whether the one the page is for may change things (upload, start jobs, edit rigs): a
    viewer's page shows no write control, rather than one that is refused when pressed."""
    principal = getattr(request.state, "principal", None)
    return principal is not None and principal.can(role="engineer", scope="write")


def _render(request: Request, template: str, *, title: str, status_code: int = 200, **context: Any) -> HTMLResponse:
    return templates.TemplateResponse(request, template, {"title": title, "can_write": can_write(request), **context},
                                      status_code=status_code)


def _not_found(request: Request, detail: str) -> HTMLResponse:
    return _render(request, "not_found.html", title="Not found", detail=detail, status_code=404)


def not_found_page(request: Request, detail: str) -> HTMLResponse:
    """The HTML 404 page a browser gets for an unknown route (a script gets the problem JSON)."""
    return _not_found(request, detail)


@router.get("/", response_class=HTMLResponse)
def overview(request: Request, session: PageSession):
    rigs, n_rigs = rig_service.list_page(session=session, limit=50, offset=0)
    datasets, n_datasets = dataset_service.list_page(session=session, limit=RECENT, offset=0)
    return _render(
        request, "overview.html", title="Overview",
        rigs=[rig_service.rig_out(r) for r in rigs], n_rigs=n_rigs,
        datasets=[dataset_service.dataset_out(d) for d in datasets], n_datasets=n_datasets,
    )


def _parameter_rows(values: dict[str, Any]) -> list[dict[str, Any]]:
    """The flat (top-level, scalar) parameters as form rows, grouped as the schema groups them.

    Nested parameters (friction per axis, motors, damping) are shown read-only as JSON: they
    are written by identification jobs, and a flat form of them would invite typos.
    """
    rows = []
    for field in parameter_schema():
        if "." in field["name"] or field.get("choices"):  # nested, or a reading (shown with the nested)
            continue
        rows.append({**field, "value": values.get(field["name"], field["default"])})
    return rows


@router.get("/rigs/{rig_id}", response_class=HTMLResponse)
def rig_page(request: Request, rig_id: PageId, session: PageSession):
    try:
        rig = rig_service.rig_out(rig_service.get(session=session, rig_id=rig_id))
    except NotFound as exc:
        return _not_found(request, exc.detail)
    nested = {k: v for k, v in rig["parameters"].items() if isinstance(v, (dict, list, str))}
    n_datasets = rig_service.dataset_count(session=session, rig_id=rig_id)
    return _render(request, "rig.html", title=f"Rig {rig['name']}", rig=rig, rows=_parameter_rows(rig["parameters"]),
                   nested=nested, n_datasets=n_datasets)


@router.get("/rigs/{rig_id}/mode-shape.json")
def rig_mode_shape(
    rig_id: PageId,
    session: PageSession,
    mode: int = Query(1, ge=0, description="0-based mode index in order of frequency."),
    model: str = Query("paper"),
    Z_g: float | None = Query(None, description="m"),
    X_g: float | None = Query(None, description="m"),
):
    """The animated mode-shape figure of one mode (Plotly JSON) for the rig page. Errors are
    problems (NotFound, Invalid) answered by the application's one problem handler."""
    params, revision = rig_service.parameters_of(session=session, rig_id=rig_id)
    try:
        fig = figures.mode_shape_figure(params, mode_index=mode, model=model, X_g=X_g, Z_g=Z_g)
    except ValueError as exc:
        raise Invalid(str(exc)) from None
    fig["layout"]["meta"]["rig_revision"] = revision
    return fig


@router.get("/rigs/{rig_id}/modes.json")
def rig_modes_views(
    rig_id: PageId,
    session: PageSession,
    model: str = Query("paper", max_length=20),
    Z_g: float | None = Query(None, description="m"),
    X_g: float | None = Query(None, description="m"),
):
    """The model's modes at a configuration as a server-built table (and Table 3's comparison
    under the 5-DOF model's), for the rig page."""
    result = dynamics_service.rig_modes(session=session, rig_id=rig_id, model=model, Z_g=Z_g, X_g=X_g, revision=None)
    where = result["configuration"]
    return modes_views(result, model=model, Z_g=where["Z_g"], X_g=where["X_g"]).model_dump(mode="json")


@router.get("/rigs/{rig_id}/revisions/diff.json")
def rig_revision_diff(rig_id: PageId, session: PageSession, a: int = Query(ge=1, le=MAX_DB_ID), b: int = Query(ge=1, le=MAX_DB_ID)):
    """What changed between two revisions of a rig, with the change in %, as a server-built table."""
    revs = {n: rig_service.revision_of(session=session, rig_id=rig_id, revision=n) for n in (a, b)}
    units = {f["name"]: f["unit"] for f in parameter_schema()}
    return revision_diff_views(revs[a], revs[b], units=units).model_dump(mode="json")


@router.get("/rigs/{rig_id}/table3.json")
def rig_table3(rig_id: PageId, session: PageSession):
    """The rig's Table 3 comparison as a server-built table (the same view as modal_analysis's)."""
    rows = dynamics_service.rig_table3(session=session, rig_id=rig_id)
    return Views(tables=[table3_table(rows)]).model_dump(mode="json")


@router.get("/rigs/{rig_id}/sweeps.json")
def rig_sweeps(rig_id: PageId, session: PageSession):
    """Natural frequencies against Z_g (a group per X_g) and against X_g (a group per Z_g), both
    models, with the rig's measured modes, as server-built views (drawn by views.js)."""
    return sweep_views(sweep_service.rig_sweeps(session=session, rig_id=rig_id)).model_dump(mode="json")


@router.get("/datasets", response_class=HTMLResponse)
def datasets_page(request: Request, session: PageSession):
    rigs, _ = rig_service.list_page(session=session, limit=500, offset=0)
    return _render(request, "datasets.html", title="Datasets", kinds=[k.to_dict() for k in KINDS.values()],
                   rigs=[{"id": r.id, "name": r.name} for r in rigs])


@router.get("/datasets/{dataset_id}", response_class=HTMLResponse)
def dataset_page(request: Request, dataset_id: PageId, session: PageSession):
    try:
        ds = dataset_service.dataset_out(dataset_service.read(session=session, dataset_id=dataset_id))
    except NotFound as exc:
        return _not_found(request, exc.detail)
    rig = rig_service.find(session=session, rig_id=ds["rig_id"]) if ds["rig_id"] is not None else None
    spec = KINDS.get(ds["kind"])
    # The first figures travel with the page (no second round trip before the first plot);
    # zooms and picks ask GET /api/v1/datasets/{id}/figures again.
    views = dataset_views(session=session, dataset_id=dataset_id, request=ViewRequest())
    made = lineage.derivations(session=session, dataset_ids=[dataset_id]).get(dataset_id)
    return _render(request, "dataset.html", title=f"Dataset {ds['name']}", ds=ds,
                   derived=None if made is None else {"job_id": made.job_id, "text": lineage.derived_text(made)},
                   views=views.model_dump(mode="json", exclude_none=True),
                   rig={"id": rig.id, "name": rig.name} if rig else None,
                   kind_description=spec.description if spec else "")


@router.get("/jobs", response_class=HTMLResponse)
def jobs_page(request: Request, session: PageSession):
    rigs, _ = rig_service.list_page(session=session, limit=500, offset=0)
    return _render(request, "jobs.html", title="Jobs", rigs=[{"id": r.id, "name": r.name} for r in rigs])


@router.get("/jobs/{job_id}", response_class=HTMLResponse)
def job_page(request: Request, job_id: PageId, session: PageSession):
    # The job itself is read by the page from GET /api/v1/jobs/{id} (the job engine owns it and
    # it changes while the page is open); here only whether it exists, so that a wrong id is a
    # 404 as on every other page.
    try:
        job_service.get(session=session, job_id=job_id)
    except NotFound as exc:
        return _not_found(request, exc.detail)
    return _render(request, "job.html", title=f"Job {job_id}", job_id=job_id)



@public_router.get("/login", response_class=HTMLResponse)
def login_page(request: Request, next: str = Query("/", max_length=2000)):
    # Only a path on this server: "//host" or "https://..." would make the page an open redirect.
    target = next if next.startswith("/") and not next.startswith("//") and "\\" not in next else "/"
    return _render(request, "login.html", title="Sign in", next_path=target)


@router.get("/tokens", response_class=HTMLResponse)
def tokens_page(request: Request):
    # The tokens are listed and created by the page through /api/v1/tokens.
    return _render(request, "tokens.html", title="API tokens", section="tokens")
