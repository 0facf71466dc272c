"""Export use cases: a dataset's channels or a job's result in the files other tools read
(UFF, MATLAB, Parquet, Arrow IPC), loaded from the store and handed to :mod:`ddfs.export`.

Every export reads the parsed channels, never the original bytes, so a job's output dataset
exports like an upload. The arrays are read inside the caller's session; the returned
:class:`Export` writes its bytes afterwards (a streamed response outlives the session).
"""

from __future__ import annotations

import io
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, Callable, Iterator, Literal, Sequence

import numpy as np
from sqlalchemy.orm import Session, sessionmaker

from ddfs.export import columnar, mat, uff
from ddfs.export.dofs import NUT_NODES, CORNER_NODES, Dof, dof_hints, locate, node_coordinates
from ddfs.jobs.registry import kinds
from ddfs.science.dynamics import corner_displacements
from ddfs.science.identification.frf_estimate import SEPARATOR
from ddfs.science.measurement import Measurement
from ddfs.services import jobs as job_service
from ddfs.services import rigs as rig_service
from ddfs.services import spool as spool_files
from ddfs.services.channel_data import check_channels
from ddfs.services.datasets import with_channels
from ddfs.services.errors import Conflict, Invalid, NotFound, found
from ddfs.storage import datasets as repo
from ddfs.storage.models import Dataset, Job

__all__ = ["Export", "dataset_columnar", "dataset_mat", "dataset_uff", "job_uff", "job_mat", "dataset_info", "job_info",
           "UFF_JOB_KINDS", "MAT_MEDIA_TYPE", "UFF_MEDIA_TYPE"]

MAT_MEDIA_TYPE = "application/x-matlab-data"
UFF_MEDIA_TYPE = "application/octet-stream"  # a 58b file mixes text headers and binary data
#: Job kinds with a UFF form: an FRF estimate (its FRFs, dataset 58) and the mode tables (55).
UFF_JOB_KINDS = ("frf_estimate", "modal_extract", "modal_analysis")


@dataclass
class Export:
    """A file ready to be sent: its name, media type and bytes, in pieces (``chunks``) or in a
    temporary file (``path``, removed by :meth:`close`)."""

    filename: str
    media_type: str
    chunks: Iterator[bytes | memoryview] | None = None
    path: Path | None = None
    headers: dict[str, str] = field(default_factory=dict)

    def body(self) -> Iterator[bytes | memoryview]:
        if self.chunks is not None:
            yield from self.chunks
            return
        assert self.path is not None
        with self.path.open("rb") as fh:
            while piece := fh.read(1 << 20):
                yield piece

    def close(self) -> None:
        if self.path is not None:
            self.path.unlink(missing_ok=True)


def file_stem(name: str) -> str:
    """A file name stem from a dataset's or a job's name."""
    stem = re.sub(r"[^\w.+-]+", "_", name).strip("._") or "export"
    return stem[:120]


def dataset_info(ds: Dataset) -> dict[str, Any]:
    """What an exported file says about its dataset (schema metadata, the .mat's ``ddfs``)."""
    return {
        "dataset_id": ds.id, "kind": ds.kind, "name": ds.name, "rig_id": ds.rig_id, "format": ds.format,
        "original_filename": ds.original_filename, "sample_rate": ds.sample_rate, "n_samples": ds.n_samples,
        "meta": ds.meta or {}, "source_ids": [s.source_id for s in ds.sources], "source_job_id": ds.source_job_id,
        "units": {c.name: c.unit for c in ds.channels}, "created_at": ds.created_at,
    }


def _stored_names(ds: Dataset, names: Sequence[str] | None) -> list[str]:
    """The stored channels named (all when ``names`` is empty); a derived one is refused."""
    stored = [c.name for c in ds.channels]
    if not names:
        return stored
    wanted = check_channels(ds, names)
    derived = [n for n in wanted if n not in stored]
    if derived:
        raise Invalid(f"{', '.join(derived)} are computed for display, not stored; the stored channels are: {', '.join(stored)}")
    return wanted


def _channels(session: Session, dataset_id: int, names: Sequence[str] | None = None
              ) -> tuple[Dataset, dict[str, np.ndarray], dict[str, str]]:
    ds = with_channels(session=session, dataset_id=dataset_id)
    wanted = _stored_names(ds, names)
    return ds, repo.load_channels(session, ds, wanted), {c.name: c.unit for c in ds.channels}


def dataset_columnar(*, session: Session, factory: sessionmaker[Session], dataset_id: int, fmt: columnar.Columnar,
                     channels: Sequence[str] | None = None) -> Export:
    """The channels (all, or those named) at full resolution as Parquet or an Arrow IPC stream,
    checked in ``session`` (404, 422 before the answer starts) and streamed from a session of
    their own (a streamed response outlives the request's): a row group or record batch of
    :data:`ddfs.export.columnar.ROW_GROUP_ROWS` rows at a time, each decoded from the store and
    encoded as the answer is sent, so a long record is never held decoded and its first bytes
    leave at once."""
    ds = with_channels(session=session, dataset_id=dataset_id)
    wanted = _stored_names(ds, channels)
    return Export(f"{file_stem(ds.name)}{columnar.EXTENSIONS[fmt]}", columnar.MEDIA_TYPES[fmt],
                  chunks=_columnar_pieces(factory, dataset_id, wanted, fmt))


def _columnar_pieces(factory: sessionmaker[Session], dataset_id: int, names: list[str], fmt: columnar.Columnar
                     ) -> Iterator[bytes | memoryview]:
    with factory() as session:
        ds = repo.get_with_channels(session, dataset_id)
        if ds is None:  # deleted since the request was checked: the answer ends short, and its reader says so
            return
        yield from _pieces(session, ds, names, fmt)


def columnar_pieces(*, session: Session, dataset_id: int, fmt: columnar.Columnar, channels: Sequence[str] | None = None
                    ) -> Iterator[bytes | memoryview]:
    """:func:`dataset_columnar`'s bytes read through the caller's ``session`` as they are taken
    (a campaign's zip writes them from its one snapshot)."""
    ds = with_channels(session=session, dataset_id=dataset_id)
    return _pieces(session, ds, _stored_names(ds, channels), fmt)


def _pieces(session: Session, ds: Dataset, names: list[str], fmt: columnar.Columnar) -> Iterator[bytes | memoryview]:
    units = {c.name: c.unit for c in ds.channels}
    schema = columnar.channels_schema({n: units[n] for n in names}, metadata=dataset_info(ds))
    blocks = repo.iter_channel_blocks(session, ds, names, columnar.ROW_GROUP_ROWS)
    yield from columnar.write_batches(schema, columnar.channel_batches(schema, blocks), fmt)


def _spool_file(tmp_dir: Path, suffix: str) -> Path:
    tmp_dir.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=tmp_dir, prefix=spool_files.prefix(), suffix=suffix)
    os.close(fd)
    return Path(name)


def _mat_export(tmp_dir: Path, filename: str, chosen: str, write: Callable[[BinaryIO | Path], str]) -> Export:
    """A .mat file written to a temporary file by ``write`` (v7.3 through the path, as HDF5
    writes; v5 through an open file), sent with the version it holds."""
    path = _spool_file(tmp_dir, ".mat")
    try:
        if chosen == "7.3":
            written = write(path)
        else:
            with path.open("wb") as out:
                written = write(out)
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    return Export(filename, MAT_MEDIA_TYPE, path=path, headers={"X-MAT-Version": written})


def dataset_mat(*, session: Session, dataset_id: int, version: mat.Version, tmp_dir: Path) -> Export:
    """Every channel as a .mat file (v5 where it fits, v7.3 beyond), written to a temporary file."""
    ds, columns, units = _channels(session, dataset_id)
    chosen = mat.choose_version(columns, version)
    return _mat_export(tmp_dir, f"{file_stem(ds.name)}.mat", chosen, lambda out: mat.write_channels_mat(
        out, columns, units, info=dataset_info(ds), sample_rate=ds.sample_rate, version=chosen))


# -- UFF ---------------------------------------------------------------------------------------


def _hints(session: Session, ds: Dataset) -> dict[str, Dof]:
    """Channel locations from the dataset's metadata over those of the datasets it came from
    (a hammer run's ``meta.hit`` is the reference of the FRFs estimated from it)."""
    hints: dict[str, Dof] = {}
    for source in repo.records(session, [s.source_id for s in ds.sources]):
        hints.update(dof_hints(source.meta or {}))
    hints.update(dof_hints(ds.meta or {}))
    return hints


def _split_frf(name: str, meta: dict[str, Any]) -> tuple[str, str]:
    """(response, reference) of an FRF channel ``<response>__<reference>`` (or an imported
    UFF FRF's ``<response>/<reference>``)."""
    outputs, inputs = meta.get("outputs") or [], meta.get("inputs") or []
    for o in outputs:
        for i in inputs:
            if name == f"{o}{SEPARATOR}{i}":
                return o, i
    for sep in (SEPARATOR, "/"):
        if sep in name:
            response, _, reference = name.partition(sep)
            return response, reference
    return name, (inputs[0] if len(inputs) == 1 else "")


def frf_records(m: Measurement, *, meta: dict[str, Any], hints: dict[str, Dof]) -> list[uff.FrfRecord]:
    """The FRFs of an ``frf`` measurement (its re/im pairs; coherences are not FRFs)."""
    out = []
    for name in m.complex_names():
        if name.endswith(f"{SEPARATOR}coh"):
            continue
        response, reference = _split_frf(name, meta)
        out.append(uff.FrfRecord(
            name=name, values=m.complex(name), unit=m.channel(f"{name}_re").unit, response_name=response, reference_name=reference,
            response=hints.get(name) or locate(response, hints), reference=hints.get(f"{name}/ref") or locate(reference, hints),
        ))
    return out


def _frf_uff(session: Session, ds: Dataset, *, binary: bool) -> bytes:
    if ds.kind != "frf":
        raise Invalid(f"UFF 58 export takes FRF datasets (kind frf); dataset {ds.id} is of kind {ds.kind!r}: "
                      "take its channels as Parquet, MAT or CSV")
    m = repo.load_measurement(session, ds)
    if "frequency" not in m:
        raise Invalid(f"dataset {ds.id} has no frequency channel to write as the UFF 58 abscissa")
    try:
        return uff.frf_uff58(m["frequency"], frf_records(m, meta=ds.meta or {}, hints=_hints(session, ds)), binary=binary,
                             quantity=(ds.meta or {}).get("quantity"), title=ds.name)
    except uff.UffError as exc:
        raise Invalid(f"dataset {ds.id} cannot be written as UFF 58: {exc}") from None


def dataset_uff(*, session: Session, dataset_id: int, binary: bool) -> Export:
    """An FRF dataset as UFF 58 (ASCII) or 58b (binary, double precision)."""
    ds = found(repo.get(session, dataset_id), "dataset", dataset_id)
    data = _frf_uff(session, ds, binary=binary)
    return Export(f"{file_stem(ds.name)}.uff", UFF_MEDIA_TYPE, chunks=iter([data]))


def _succeeded(session: Session, job_id: int) -> Job:
    job = job_service.get(session=session, job_id=job_id)
    if job.status != "succeeded":
        raise Conflict(f"job {job_id} is {job.status}; only a succeeded job's result is exported")
    return job


def _typed(job: Job):
    result, problem = job_service.typed_result(job)
    if result is None:
        raise Conflict(f"job {job.id} has no result to export: {problem or 'none was stored'}")
    return result


def _rig_of(session: Session, job: Job):
    """The rig parameters a job ran on, else those of its input datasets' one rig, else None."""
    rig_id, revision = job.rig_id, job.rig_revision
    if rig_id is None:
        rigs = {r.rig_id for r in repo.records(session, list(job.dataset_ids or []))}
        rig_id, revision = (rigs.pop(), None) if len(rigs) == 1 else (None, None)
    if rig_id is None:
        return None
    try:
        return rig_service.parameters_of(session=session, rig_id=rig_id, revision=revision)[0]
    except NotFound:
        return None


def _extracted_modes(session: Session, job: Job, result) -> list[uff.ModeRecord]:
    """modal_extract's modes on the nodes their channels name (the first reference of each)."""
    hints_of: dict[int, dict[str, Dof]] = {}
    for ds_id in job.dataset_ids or []:
        ds = repo.get(session, ds_id)
        if ds is not None:
            hints_of[ds.id] = _hints(session, ds)
    first = next(iter(hints_of.values()), {})
    modes = []
    for number, mode in enumerate(result.modes, start=1):
        shape: dict[tuple[int, int], complex] = {}
        for channel, (re_, im_) in mode.shape.items():
            owner, _, name = channel.partition(":") if re.match(r"^\d+:", channel) else ("", "", channel)
            hints = hints_of.get(int(owner), {}) if owner else first
            response = hints.get(name) or locate(_split_frf(name, {})[0], hints)
            key = (response.node, response.direction)
            if response.node and key not in shape:
                shape[key] = complex(re_, im_)
        modes.append(uff.ModeRecord(number, mode.frequency_hz, mode.damping_ratio, shape))
    return modes


def _model_modes(params, result) -> list[uff.ModeRecord]:
    """modal_analysis's modes at the corners (eq. 8-9) and, in the 5-DOF model, the nuts."""
    dofs = list(result.dofs)
    out = []
    for mode in result.modes:
        q = np.array([mode.shape[d] for d in dofs], dtype=float)
        corners = corner_displacements(params, q, model=result.model, X_g=result.configuration.X_g, Z_g=result.configuration.Z_g)
        shape: dict[tuple[int, int], complex] = {}
        for corner, node in CORNER_NODES.items():
            for k in range(3):
                shape[(node, k + 1)] = float(corners[corner][k])
        for dof, node in NUT_NODES.items():
            if dof in mode.shape:
                shape[(node, 2)] = float(mode.shape[dof])
        out.append(uff.ModeRecord(mode.index + 1, mode.frequency_hz, 0.0, shape, modal_mass=1.0))
    return out


def job_uff(*, session: Session, job_id: int, binary: bool = True, geometry: bool = True) -> Export:
    """A job's result as UFF: an ``frf_estimate``'s FRFs (58/58b), the modes of a
    ``modal_extract`` or ``modal_analysis`` (55, with the corners as 15 and the outline as 82)."""
    job = _succeeded(session, job_id)
    if job.kind not in UFF_JOB_KINDS:
        raise Invalid(f"UFF export takes {', '.join(UFF_JOB_KINDS)} jobs; job {job_id} is {job.kind!r}: take its result as MAT")
    name = f"ddfs-job-{job.id}-{job.kind}.uff"
    if job.kind == "frf_estimate":
        outputs = list(job.output_dataset_ids or [])
        ds = repo.get(session, outputs[0]) if outputs else None
        if ds is None:
            raise Conflict(f"job {job_id} has no stored FRF dataset")
        return Export(name, UFF_MEDIA_TYPE, chunks=iter([_frf_uff(session, ds, binary=binary)]))
    result = _typed(job)
    params = _rig_of(session, job)
    if params is None and (geometry or job.kind == "modal_analysis"):
        raise Conflict(f"job {job_id} has no rig, so the stage's corner coordinates (L, a) are unknown"
                       + ("" if job.kind == "modal_analysis" else "; ask with geometry=false for the mode records alone"))
    if job.kind == "modal_extract":
        modes, complex_shapes = _extracted_modes(session, job, result), True
        spec = uff.QUANTITY_DATA_TYPE.get(result.frf_kind, 8)
        where = f"modal_extract of dataset(s) {', '.join(map(str, job.dataset_ids or []))}"
    else:
        modes, complex_shapes, spec = _model_modes(params, result), False, 8
        where = f"{result.model} model at Z_g = {result.configuration.Z_g:g} m, X_g = {result.configuration.X_g:g} m"
    try:
        data = uff.modes_uff(modes, geometry=node_coordinates(params) if geometry and params is not None else None,
                             complex_shapes=complex_shapes, spec_data_type=spec, title=f"DDFS Lab job {job.id} {job.kind}",
                             description=where)
    except uff.UffError as exc:
        raise Invalid(f"job {job_id}'s modes cannot be written as UFF 55: {exc}") from None
    return Export(name, UFF_MEDIA_TYPE, chunks=iter([data]))


# -- results -----------------------------------------------------------------------------------


def job_info(job: Job) -> dict[str, Any]:
    """What an exported file says about its job."""
    return {"job_id": job.id, "kind": job.kind, "rig_id": job.rig_id, "rig_revision": job.rig_revision,
            "dataset_ids": list(job.dataset_ids or []), "output_dataset_ids": list(job.output_dataset_ids or []),
            "params": job.params or {}, "code_version": job.code_version, "finished_at": job.finished_at}


def job_mat(*, session: Session, job_id: int, version: mat.Version = "auto", tmp_dir: Path) -> Export:
    """A succeeded job's result as a .mat file with the units its kind declares: v5 where it
    fits (a struct of under 2 GiB: every result the built-in kinds make), v7.3 beyond."""
    job = _succeeded(session, job_id)
    result = _typed(job)
    spec = kinds().get(job.kind)
    units = mat.schema_units(spec.result.model_json_schema()) if spec is not None else {}
    values = result.model_dump(mode="json")
    chosen = mat.result_version(mat.matlab_value(values), version)
    return _mat_export(tmp_dir, f"ddfs-job-{job.id}-{job.kind}.mat", chosen, lambda out: mat.write_result_mat(
        out, values, units=units, info=job_info(job), version=chosen))


def table_export(*, job_id: int, table: dict[str, Any], fmt: Literal["parquet", "arrow"], info: dict[str, Any]) -> Export:
    """One of a job's view tables as Parquet or Arrow (the views are built by the pages layer)."""
    built = columnar.view_table(table, metadata=info)
    return Export(f"ddfs-job-{job_id}-{table['id']}{columnar.EXTENSIONS[fmt]}", columnar.MEDIA_TYPES[fmt],
                  chunks=iter([columnar.as_bytes(built, fmt)]))


def job_info_of(*, session: Session, job_id: int) -> dict[str, Any]:
    return job_info(job_service.get(session=session, job_id=job_id))

