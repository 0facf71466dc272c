"""Dataset use cases of the stored rows: list, read, change, delete. Uploads are
:mod:`ddfs.services.uploads`, channel values :mod:`ddfs.services.channel_data`, files out
:mod:`ddfs.services.downloads` and :mod:`ddfs.services.exports`."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from ddfs.ingest import IngestLimits
from ddfs.ingest.limits import DEFAULT_LIMITS
from ddfs.ingest.errors import IngestError
from ddfs.ingest.validate import check_meta, is_finite_number, kind_spec, meta_number
from ddfs.services.errors import Conflict, Invalid, found
from ddfs.services.form_fields import parse_tags
from ddfs.services.rigs import merge_patch
from ddfs.storage import datasets as repo
from ddfs.storage import jobs as job_repo
from ddfs.storage import rigs as rig_repo
from ddfs.storage.models import Dataset


def check_rig(session: Session, rig_id: int | None) -> None:
    if rig_id is not None and rig_repo.get(session, rig_id) is None:
        raise Invalid(f"rig_id {rig_id} does not exist")


def list_page(*, session: Session, limit: int, offset: int, **filters: Any) -> tuple[list[repo.DatasetRecord], int]:
    """A page of datasets, read for display (:func:`dataset_out`); ``filters`` are the fields
    of :class:`ddfs.storage.datasets.DatasetFilter`."""
    return repo.list_records(session, repo.DatasetFilter(**filters), limit=limit, offset=offset)


def get(*, session: Session, dataset_id: int) -> Dataset:
    return found(repo.get(session, dataset_id), "dataset", dataset_id)


def with_channels(*, session: Session, dataset_id: int) -> Dataset:
    """:func:`get` for a read of the dataset's data: its channels loaded, not its tags and sources."""
    return found(repo.get_with_channels(session, dataset_id), "dataset", dataset_id)


def read(*, session: Session, dataset_id: int) -> repo.DatasetRecord:
    """The dataset as read for display (:func:`dataset_out`), without the ORM's cost."""
    return found(repo.record(session, dataset_id), "dataset", dataset_id)


def dataset_out(ds: Dataset | repo.DatasetRecord) -> dict[str, Any]:
    return {
        "id": ds.id,
        "kind": ds.kind,
        "rig_id": ds.rig_id,
        "name": ds.name,
        "format": ds.format,
        "original_filename": ds.original_filename,
        "size": ds.size,
        "sha256": ds.sha256,
        "channels": [
            {"name": c.name, "unit": c.unit, "length": c.length, "minimum": c.minimum, "maximum": c.maximum} for c in ds.channels
        ],
        "sample_rate": ds.sample_rate,
        "n_samples": ds.n_samples,
        "meta": ds.meta or {},
        "import_settings": (ds.meta or {}).get("import_settings"),
        "tags": [t.tag for t in ds.tags],
        "warnings": list(ds.warnings or []),
        "source_ids": [s.source_id for s in ds.sources],
        "source_job_id": ds.source_job_id,
        "created_at": ds.created_at,
        "updated_at": ds.updated_at,
    }


def patch(
    *, session: Session, dataset_id: int, name: str | None, tags: list[str] | None, meta: dict[str, Any] | None, rig_id: int | None,
    rig_id_set: bool, limits: IngestLimits = DEFAULT_LIMITS,
) -> Dataset:
    ds = get(session=session, dataset_id=dataset_id)
    if name is not None:
        ds.name = name
    if tags is not None:
        repo.set_tags(session, ds, parse_tags(tags))
    if meta is not None:
        merged = merge_patch(ds.meta or {}, meta)
        limits.check_meta(merged, what="meta with this change")
        try:  # the keys the change sets, by the upload's own rules (the jobs read meta.inputs and more)
            check_meta(kind_spec(ds.kind), {k: v for k, v in meta.items() if v is not None})
        except IngestError as exc:
            raise Invalid(exc.detail) from None
        for key in ("Z_g", "X_g"):
            value = merged.get(key)
            if value is not None and not is_finite_number(value):
                raise Invalid(f"meta.{key} must be a finite number in metres, got {value!r}")
        ds.meta = merged
        ds.z_g = meta_number(merged, "Z_g")
        ds.x_g = meta_number(merged, "X_g")
    if rig_id_set:
        check_rig(session, rig_id)
        ds.rig_id = rig_id
    session.flush()
    return ds


def delete(*, session: Session, dataset_id: int) -> None:
    ds = get(session=session, dataset_id=dataset_id)
    derived = repo.derived_ids(session, dataset_id)
    if derived:
        raise Conflict(f"dataset {dataset_id} is the source of dataset(s) {', '.join(map(str, derived))}; delete those first")
    used_by = job_repo.using_dataset(session, dataset_id)
    if used_by:
        raise Conflict(f"dataset {dataset_id} is an input of job(s) {', '.join(map(str, used_by[:20]))}, whose results "
                       "depend on it; it is kept")
    repo.delete(session, ds)
