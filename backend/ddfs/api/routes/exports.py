"""Downloads in the formats other tools read: a dataset's channels as Parquet, Arrow IPC or
MATLAB, an FRF as UFF 58, a job's result as UFF (FRFs, mode tables with geometry) or MATLAB, a
job's view tables as CSV, Parquet or Arrow. Reads: a viewer may take them all."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import StreamingResponse
from starlette.background import BackgroundTask

from ddfs.api.deps import SessionDep, SettingsDep, read_in_thread
from ddfs.api.request_body import BoundedRoute
from ddfs.api.routes.datasets import attachment
from ddfs.api.schemas import IdPath
from ddfs.export import columnar
from ddfs.pages.figures import job_views
from ddfs.pages.report import table_csv
from ddfs.services import campaign_export
from ddfs.services import exports as service
from ddfs.services.errors import Conflict, NotFound

router = APIRouter(tags=["exports"], route_class=BoundedRoute)

_PROBLEM = {"content": {"application/problem+json": {"schema": {"type": "object"}}}}
_ERRORS: dict[int | str, dict[str, Any]] = {
    404: {"description": "No such dataset or job.", **_PROBLEM},
    409: {"description": "The job has not succeeded, or lacks what the file needs (its rig, its stored FRF).", **_PROBLEM},
    422: {"description": "This dataset or job has no such form (e.g. UFF 58 of a time record), or a bad parameter.", **_PROBLEM},
}


def _file(media_type: str, what: str, *, headers: dict[str, str] | None = None) -> dict[int | str, dict[str, Any]]:
    ok: dict[str, Any] = {"description": what, "content": {media_type: {"schema": {"type": "string", "format": "binary"}}}}
    if headers:
        ok["headers"] = {name: {"description": text, "schema": {"type": "string"}} for name, text in headers.items()}
    return {200: ok, **_ERRORS}


def _send(export: service.Export) -> StreamingResponse:
    return StreamingResponse(export.body(), media_type=export.media_type, background=BackgroundTask(export.close),
                             headers={"Content-Disposition": attachment(export.filename), **export.headers})


_MAT_VERSION = {"X-MAT-Version": "The MAT-file version written: 5 or 7.3."}
_CHANNELS = Query(None, description="Stored channel names, as repeated parameters or comma-separated; all when omitted.")


_COLUMNAR_DESCRIPTION = {
    "parquet": "Every channel at full resolution as an Apache Parquet file (float64, nulls past a shorter channel's end); each "
               "field's metadata holds its SI unit (unit), the schema's metadata the dataset (ddfs, JSON). pandas, polars, pyarrow.",
    "arrow": "Every channel at full resolution as an Arrow IPC stream (pyarrow.ipc.open_stream), units and metadata as in the Parquet form.",
}


def _columnar_route(fmt: columnar.Columnar) -> None:
    async def dataset_columnar(dataset_id: IdPath, request: Request, session: SessionDep, channels: list[str] | None = _CHANNELS):
        factory = request.app.state.session_factory
        export = await read_in_thread(session, lambda: service.dataset_columnar(session=session, factory=factory, dataset_id=dataset_id,
                                                                                fmt=fmt, channels=channels))
        return _send(export)

    dataset_columnar.__name__ = f"dataset_{fmt}"
    router.add_api_route(f"/datasets/{{dataset_id}}/{fmt}", dataset_columnar, methods=["GET"], response_class=StreamingResponse,
                         summary=f"Dataset channels as {'Parquet' if fmt == 'parquet' else 'an Arrow IPC stream'}",
                         description=_COLUMNAR_DESCRIPTION[fmt], responses=_file(columnar.MEDIA_TYPES[fmt], _COLUMNAR_DESCRIPTION[fmt]))


for _fmt in ("parquet", "arrow"):
    _columnar_route(_fmt)  # type: ignore[arg-type]


@router.get("/datasets/{dataset_id}/mat", response_class=StreamingResponse,
            responses=_file(service.MAT_MEDIA_TYPE, "One variable per channel (column vectors; an FRF's re/im pair as one complex "
                            "vector), the struct units (SI, as text), sample_rate (Hz) and ddfs (the dataset, JSON text).", headers=_MAT_VERSION))
async def dataset_mat(dataset_id: IdPath, session: SessionDep, settings: SettingsDep,
                      version: Literal["auto", "5", "7.3"] = Query("auto", description=(
                          "MAT-file version: auto writes v5 (scipy.io.loadmat) unless a variable reaches 2 GiB, then v7.3 (HDF5, h5py)."))):
    """The dataset's channels as a MATLAB .mat file."""
    export = await read_in_thread(session, lambda: service.dataset_mat(session=session, dataset_id=dataset_id, version=version,
                                                                 tmp_dir=settings.data_dir / "tmp"))
    return _send(export)


_UFF_BINARY = Query(True, description="58b (binary, double precision: every bit) or 58 (ASCII, 12 significant digits).")


@router.get("/datasets/{dataset_id}/uff", response_class=StreamingResponse,
            responses=_file(service.UFF_MEDIA_TYPE, "A units record (164, SI) and one dataset 58 record per FRF (function type 4), "
                            "with response and reference node and direction, entity names and the unit label."))
async def dataset_uff(dataset_id: IdPath, session: SessionDep, binary: bool = _UFF_BINARY):
    """An FRF dataset (kind ``frf``) as a UFF file of dataset 58 records (Simcenter Testlab, ME'scope, pyuff).

    Each channel's node and direction come from the dataset's ``meta.dofs`` (``{channel: "c1.y"}``),
    an imported UFF file's records, a hammer run's ``meta.hit``, or the channel's name
    (``acc_c1_y``: corner 1, +Y); corners c1-c4 are nodes 1-4, the nuts y1, y2 nodes 5, 6."""
    export = await read_in_thread(session, lambda: service.dataset_uff(session=session, dataset_id=dataset_id, binary=binary))
    return _send(export)


@router.get("/jobs/{job_id}/uff", response_class=StreamingResponse,
            responses=_file(service.UFF_MEDIA_TYPE, "frf_estimate: its FRFs as dataset 58 records. modal_extract, modal_analysis: "
                            "units (164), the corners and nuts (15, m), the stage outline (82) and one dataset 55 per mode "
                            "(modal_extract: complex modes, analysis type 3; modal_analysis: normal modes, type 2)."))
async def job_uff(job_id: IdPath, session: SessionDep, binary: bool = _UFF_BINARY,
                  geometry: bool = Query(True, description="Write the nodes (15) and the outline (82); needs the job's rig.")):
    """A succeeded ``frf_estimate``, ``modal_extract`` or ``modal_analysis`` job as a UFF file:
    a mode of the file can be animated on the stage in another tool."""
    export = await read_in_thread(session, lambda: service.job_uff(session=session, job_id=job_id, binary=binary, geometry=geometry))
    return _send(export)


@router.get("/jobs/{job_id}/mat", response_class=StreamingResponse,
            responses=_file(service.MAT_MEDIA_TYPE, "The struct result (the typed result), the struct units mirroring it (the unit "
                            "of every quantity its kind declares) and ddfs (the job, JSON text); MAT v5 where it fits, v7.3 beyond.",
                            headers=_MAT_VERSION))
async def job_mat(job_id: IdPath, session: SessionDep, settings: SettingsDep,
                  version: Literal["auto", "5", "7.3"] = Query("auto", description=(
                      "MAT-file version: auto writes v5 (scipy.io.loadmat) unless the result reaches 2 GiB, then v7.3 (HDF5, h5py)."))):
    """A succeeded job's result as a MATLAB .mat file."""
    export = await read_in_thread(session, lambda: service.job_mat(session=session, job_id=job_id, version=version,
                                                             tmp_dir=settings.data_dir / "tmp"))
    return _send(export)


_TABLE_MEDIA = {"csv": "text/csv; charset=utf-8", **columnar.MEDIA_TYPES}


@router.get("/jobs/{job_id}/tables/{table_id}.{fmt}", response_class=StreamingResponse, responses={
    200: {"description": "The table with exact values: CSV with units in the header row, or Parquet / Arrow with each column's "
                         "unit and label in its field metadata.",
          "content": {media: {"schema": {"type": "string", **({} if fmt == "csv" else {"format": "binary"})}} for fmt, media in _TABLE_MEDIA.items()}},
    **_ERRORS})
async def job_table(job_id: IdPath, table_id: str, fmt: Literal["csv", "parquet", "arrow"], session: SessionDep):
    """One table of a succeeded job's views (the tables its page shows; ``GET /jobs/{id}/figures``
    lists them) as CSV, Parquet or Arrow."""

    def build() -> service.Export:
        views = job_views(session=session, job_id=job_id).model_dump(mode="json")
        table = next((t for t in views.get("tables", []) if t["id"] == table_id), None)
        if table is None:
            raise NotFound(f"job {job_id} has no table {table_id!r}; its tables are: {', '.join(t['id'] for t in views.get('tables', [])) or 'none'}")
        if fmt == "csv":
            return service.Export(f"ddfs-job-{job_id}-{table_id}.csv", _TABLE_MEDIA["csv"], chunks=iter([table_csv(table).encode("utf-8")]))
        return service.table_export(job_id=job_id, table=table, fmt=fmt, info=service.job_info_of(session=session, job_id=job_id))

    return _send(await read_in_thread(session, build))


@router.get("/rigs/{rig_id}/campaign.zip", response_class=StreamingResponse,
            responses=_file("application/zip", "manifest.json (the rig with its revisions, the configurations, every dataset and job "
                            "with its lineage and files), measured/ (each upload's original file), derived/ (job outputs' channels as "
                            "Parquet), frf/ (each FRF as UFF 58b), modes/ (each mode table as UFF 55 with 15 and 82), tables/ (each "
                            "succeeded job's result tables as CSV and Parquet)."))
async def campaign_zip(rig_id: IdPath, request: Request, session: SessionDep):
    """A rig's whole measurement campaign as one zip, written while it is sent."""
    await read_in_thread(session, lambda: campaign_export.check_rig(session=session, rig_id=rig_id))

    def tables_of(s, job_id: int) -> list[tuple[dict, str]]:
        try:
            views = job_views(session=s, job_id=job_id).model_dump(mode="json")
        except Conflict:  # a result no longer drawn (an older version's): the manifest lists the job
            return []
        return [(t, table_csv(t)) for t in views.get("tables", [])]

    body = campaign_export.campaign_zip(request.app.state.session_factory, rig_id=rig_id, tables_of=tables_of)
    return StreamingResponse(body, media_type="application/zip",
                             headers={"Content-Disposition": attachment(f"ddfs-rig-{rig_id}-campaign.zip")})
