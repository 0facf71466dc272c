"""A rig's whole campaign as one zip, for an archive or another tool::

    manifest.json                      the rig with every revision, the configurations (Z_g, X_g),
                                       every dataset and job with its lineage, and each file below
    measured/<id>-<file>               each uploaded dataset's original file, as it was uploaded
    derived/<id>-<name>.parquet        each dataset a job made, its channels (it has no original)
    frf/<id>-<name>.uff                each FRF dataset as UFF 58b (double precision)
    modes/job-<id>-<kind>.uff          each succeeded modal_extract / modal_analysis job's modes:
                                       UFF 164, 15 (nodes), 82 (outline), 55 (one per mode)
    tables/job-<id>-<table>.csv        each succeeded job's result tables (its page's tables),
    tables/job-<id>-<table>.parquet    exact values, units in the header / the field metadata

The zip is written while it is sent: each entry is read from the store and written in turn,
with a session of its own (a streamed response outlives the request's session). What cannot be
written (an FRF with a NaN, modes on no known node) is listed in the manifest's ``skipped``
with the reason instead of failing the whole archive.
"""

from __future__ import annotations

import datetime as _dt
import json
import zipfile
from typing import Any, Callable, Iterator

from sqlalchemy.orm import Session, sessionmaker

from ddfs import __version__
from ddfs.export import columnar
from ddfs.services import exports
from ddfs.services import rigs as rig_service
from ddfs.services.errors import ServiceError
from ddfs.storage import blobs
from ddfs.storage import datasets as repo
from ddfs.storage import jobs as job_repo

__all__ = ["TablesOf", "check_rig", "campaign_zip", "MAX_DATASETS", "MAX_JOBS"]

#: One rig's datasets and jobs that one archive holds (a campaign of a few hundred runs fits).
MAX_DATASETS = 5000
MAX_JOBS = 5000
#: A job's result tables: ``tables_of(session, job_id) -> [(view table, its CSV text)]``, given
#: by the caller (the pages build the views and own their CSV form).
TablesOf = Callable[[Session, int], list[tuple[dict[str, Any], str]]]
_COMPRESSED = (".csv", ".json", ".txt", ".tsv", ".lvm", ".dat", ".asc")
_MODE_KINDS = ("modal_extract", "modal_analysis")


def check_rig(*, session: Session, rig_id: int) -> None:
    """NotFound unless the rig exists (before a streamed answer starts)."""
    rig_service.get(session=session, rig_id=rig_id)


def _iso(value: Any) -> Any:
    return value.isoformat() if isinstance(value, (_dt.datetime, _dt.date)) else value


def _rig_entry(session: Session, rig_id: int) -> dict[str, Any]:
    rig = rig_service.get(session=session, rig_id=rig_id)
    return {"id": rig.id, "name": rig.name, "description": rig.description, "current_revision": rig.current_revision,
            "revisions": [{"revision": r.revision, "parameters": r.parameters, "note": r.note, "created_at": _iso(r.created_at)}
                          for r in sorted(rig.revisions, key=lambda r: r.revision)]}


class _Archive:
    """The zip being written into a :class:`~ddfs.export.columnar.Drain`: each entry's bytes are
    handed out as they are written, and what cannot be written is kept in :attr:`skipped` with
    its reason."""

    def __init__(self, zf: zipfile.ZipFile, sink: columnar.Drain) -> None:
        self.zf, self.sink = zf, sink
        self.skipped: list[dict[str, Any]] = []

    def entry(self, name: str, pieces: Iterator[bytes] | list[bytes]) -> Iterator[bytes]:
        """Write one entry (deflated when its name says text), yielding the zip's bytes."""
        info = zipfile.ZipInfo(name, date_time=_dt.datetime.now(_dt.timezone.utc).timetuple()[:6])
        info.compress_type = zipfile.ZIP_DEFLATED if name.lower().endswith(_COMPRESSED) else zipfile.ZIP_STORED
        with self.zf.open(info, "w", force_zip64=True) as out:
            for piece in pieces:
                out.write(piece)
                yield from self.sink.take()
        yield from self.sink.take()

    def attempt(self, what: dict[str, Any], make: Callable[[], Any]) -> Any:
        """``make()``, or None with ``what`` and the reason listed as skipped."""
        try:
            return make()
        except ServiceError as exc:
            self.skipped.append({**what, "reason": exc.detail})
            return None


def campaign_zip(factory: sessionmaker[Session], *, rig_id: int, tables_of: TablesOf) -> Iterator[bytes]:
    """The campaign of ``rig_id`` as zip bytes, piece by piece (see the module docstring)."""
    sink = columnar.Drain()
    with factory() as session, zipfile.ZipFile(sink, "w", allowZip64=True) as zf:
        archive = _Archive(zf, sink)
        manifest: dict[str, Any] = {"format": "ddfs-campaign/1", "ddfs_version": __version__,
                                    "exported_at": _dt.datetime.now(_dt.timezone.utc).isoformat(), "rig": _rig_entry(session, rig_id)}
        datasets: list[dict[str, Any]] = []
        configurations: dict[tuple[Any, Any], list[int]] = {}
        yield from _dataset_entries(session, archive, rig_id=rig_id, datasets=datasets, configurations=configurations)
        session.expunge_all()  # the rows are written out: the identity map need not keep them
        job_entries: list[dict[str, Any]] = []
        yield from _job_entries(session, archive, rig_id=rig_id, tables_of=tables_of, jobs=job_entries)
        manifest["configurations"] = [{"Z_g": z, "X_g": x, "dataset_ids": ids}
                                      for (z, x), ids in sorted(configurations.items(), key=lambda kv: (kv[0][0] is None, kv[0][0] or 0, kv[0][1] or 0))]
        manifest["datasets"] = datasets
        manifest["jobs"] = job_entries
        manifest["lineage"] = ([{"dataset_id": d["id"], "from_datasets": d["source_ids"], "from_job": d["source_job_id"]}
                                for d in datasets if d["source_ids"] or d["source_job_id"]]
                               + [{"job_id": j["job_id"], "from_datasets": j["dataset_ids"], "to_datasets": j["output_dataset_ids"],
                                   "rig_revision": j["rig_revision"]} for j in job_entries])
        manifest["skipped"] = archive.skipped
        yield from archive.entry("manifest.json", [json.dumps(manifest, indent=1, default=str, sort_keys=False).encode("utf-8")])
    yield from sink.take()


def _dataset_entries(session: Session, archive: _Archive, *, rig_id: int, datasets: list[dict[str, Any]],
                     configurations: dict[tuple[Any, Any], list[int]]) -> Iterator[bytes]:
    """Each dataset of the rig written (its original file, or a job output's channels as
    Parquet; an FRF also as UFF 58b), its manifest entry appended to ``datasets`` and its id to
    its (Z_g, X_g) configuration."""
    rows, _ = repo.list_page(session, repo.DatasetFilter(rig_id=rig_id), limit=MAX_DATASETS, offset=0)
    for ds in sorted(rows, key=lambda d: d.id):
        meta = ds.meta or {}
        files: list[str] = []
        stem = f"{ds.id}-{exports.file_stem(ds.name)}"
        has_original = ds.source_job_id is None and ds.sha256 is not None  # a job's output has no original file
        if has_original:
            name = f"measured/{ds.id}-{exports.file_stem(ds.original_filename)}"
            yield from archive.entry(name, blobs.iter_bytes(session, ds.sha256))
        else:
            name = f"derived/{stem}.parquet"
            yield from archive.entry(name, exports.columnar_pieces(session=session, dataset_id=ds.id, fmt="parquet"))
        files.append(name)
        if ds.kind == "frf":
            export = archive.attempt({"dataset_id": ds.id, "file": "UFF 58"},
                                     lambda: exports.dataset_uff(session=session, dataset_id=ds.id, binary=True))
            if export is not None:
                yield from archive.entry(f"frf/{stem}.uff", export.body())
                files.append(f"frf/{stem}.uff")
        if meta.get("Z_g") is not None or meta.get("X_g") is not None:
            configurations.setdefault((meta.get("Z_g"), meta.get("X_g")), []).append(ds.id)
        datasets.append({"id": ds.id, "kind": ds.kind, "name": ds.name, "format": ds.format, "original_filename": ds.original_filename,
                         "sha256": ds.sha256 if has_original else None, "size": ds.size if has_original else None,
                         "sample_rate": ds.sample_rate, "n_samples": ds.n_samples, "Z_g": meta.get("Z_g"), "X_g": meta.get("X_g"),
                         "meta": meta, "tags": [t.tag for t in ds.tags], "channels": [{"name": c.name, "unit": c.unit, "length": c.length}
                                                                                   for c in ds.channels],
                         "source_ids": [s.source_id for s in ds.sources], "source_job_id": ds.source_job_id,
                         "measured": ds.source_job_id is None, "created_at": _iso(ds.created_at), "files": files})


def _job_entries(session: Session, archive: _Archive, *, rig_id: int, tables_of: TablesOf,
                 jobs: list[dict[str, Any]]) -> Iterator[bytes]:
    """Each job of the rig: a succeeded one's modes as UFF 55 (mode kinds) and its result tables
    as CSV and Parquet written, its manifest entry appended to ``jobs``."""
    rows, _ = job_repo.list_page(session, job_repo.JobFilter(rig_id=rig_id), limit=MAX_JOBS, offset=0)
    for job in sorted(rows, key=lambda j: j.id):
        files = []
        if job.status == "succeeded":
            if job.kind in _MODE_KINDS:
                export = archive.attempt({"job_id": job.id, "file": "UFF 55"}, lambda: exports.job_uff(session=session, job_id=job.id))
                if export is not None:
                    name = f"modes/job-{job.id}-{job.kind}.uff"
                    yield from archive.entry(name, export.body())
                    files.append(name)
            tables = archive.attempt({"job_id": job.id, "file": "tables"}, lambda: tables_of(session, job.id)) or []
            for table, csv_text in tables:
                base = f"tables/job-{job.id}-{exports.file_stem(table['id'])}"
                yield from archive.entry(f"{base}.csv", [csv_text.encode("utf-8")])
                built = columnar.view_table(table, metadata=exports.job_info(job))
                yield from archive.entry(f"{base}.parquet", columnar.chunks(built, "parquet"))
                files += [f"{base}.csv", f"{base}.parquet"]
        jobs.append({**{k: _iso(v) for k, v in exports.job_info(job).items()}, "status": job.status, "error": job.error,
                     "created_at": _iso(job.created_at), "files": files})
