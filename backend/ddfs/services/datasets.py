"""Dataset use cases: upload (ingest + store), read, change, delete, channel data."""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, Iterator, Sequence

import numpy as np
from sqlalchemy.orm import Session

from ddfs.ingest import KINDS, IngestError, IngestLimits, ParsedDataset, csv_header, parse_file
from ddfs.ingest.csv_writer import column_blocks_csv
from ddfs.ingest.isolated import Isolation, ParseChild, ParsedOutline, parse_slots, warm_up
from ddfs.ingest.limits import DEFAULT_LIMITS, check_json_depth
from ddfs.ingest.validate import is_finite_number
from ddfs.science.decimation import Decimated, decimate, from_overview, minmax_indices, overview_may_serve
from ddfs.services import spool as spool_files
from ddfs.services.derived_channels import derived_for
from ddfs.services.errors import Conflict, Invalid, NotFound, TooLarge
from ddfs.services.rigs import merge_patch
from ddfs.storage import arrays, blobs
from ddfs.storage import datasets as repo
from ddfs.storage import jobs as job_repo
from ddfs.storage import rigs as rig_repo
from ddfs.storage.database import session_scope
from ddfs.storage.models import Dataset

COPY_CHUNK = 1 << 20
MAX_POINTS_DEFAULT = 10_000
MAX_POINTS_LIMIT = 1_000_000
#: ``max_points=0``: every sample of the range, not decimated.
FULL_RESOLUTION = 0
#: Values a full-resolution JSON answer may hold (channels x samples): 4 M values are ~80 MB
#: of JSON; a longer record goes out as Parquet or Arrow (GET /datasets/{id}/parquet).
FULL_RESOLUTION_LIMIT = 4_000_000


@dataclass(frozen=True)
class Spooled:
    """An upload copied to a named file on disk (the importers want a path), with its digest."""

    path: Path
    sha256: str
    size: int


def spool(stream: BinaryIO, *, tmp_dir: Path, max_bytes: int) -> Spooled:
    """Copy ``stream`` to a named temporary file, hashing as it goes and stopping at ``max_bytes``."""
    tmp_dir.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=tmp_dir, prefix=spool_files.prefix())
    digest, size = hashlib.sha256(), 0
    try:
        with os.fdopen(fd, "wb") as out:
            while chunk := stream.read(COPY_CHUNK):
                size += len(chunk)
                if size > max_bytes:
                    raise TooLarge(f"the file is larger than the limit of {max_bytes / 2**20:g} MiB (DDFS_MAX_UPLOAD_MB)")
                digest.update(chunk)
                out.write(chunk)
    except BaseException:
        os.unlink(name)
        raise
    return Spooled(Path(name), digest.hexdigest(), size)


def parse_meta(raw: str | None, *, max_depth: int = DEFAULT_LIMITS.max_json_depth) -> dict[str, Any]:
    if raw is None or raw.strip() == "":
        return {}
    check_json_depth(raw, limit=max_depth, what="meta")  # before json.loads, which recurses
    try:
        meta = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise Invalid(f"meta must be a JSON object; it is not valid JSON ({exc.msg} at character {exc.pos})") from None
    if not isinstance(meta, dict):
        raise Invalid(f"meta must be a JSON object, got {type(meta).__name__}")
    return meta


def parse_tags(raw: str | Sequence[str] | None) -> list[str]:
    """Tags as a JSON list, or comma separated."""
    if raw is None:
        return []
    if isinstance(raw, str):
        text = raw.strip()
        if text.startswith("["):
            try:
                values = json.loads(text)
            except json.JSONDecodeError:
                raise Invalid("tags must be a JSON list of strings or a comma-separated string") from None
        else:
            values = text.split(",")
    else:
        values = list(raw)
    if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
        raise Invalid("every tag must be a string")
    tags = sorted({v.strip() for v in values if v.strip()})
    too_long = [t for t in tags if len(t) > 100]
    if too_long:
        raise Invalid(f"tags are limited to 100 characters: {too_long[0][:40]}...")
    return tags


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise Invalid(f"unknown dataset kind {kind!r}; the kinds are: {', '.join(sorted(KINDS))}")


# Column sizes of the store (storage/models.py); PostgreSQL refuses longer values.
MAX_NAME, MAX_FILENAME, MAX_CHANNEL_NAME, MAX_UNIT = 300, 500, 200, 50


def _check_lengths(*, filename: str, name: str | None) -> None:
    if len(Path(filename).name) > MAX_FILENAME:
        raise Invalid(f"the file name is longer than {MAX_FILENAME} characters")
    if name is not None and len(name) > MAX_NAME:
        raise Invalid(f"name is longer than {MAX_NAME} characters")


def _check_channels(measurement) -> None:
    for c in measurement.channels:
        if len(c.name) > MAX_CHANNEL_NAME:
            raise Invalid(f"channel name {c.name[:40]!r}... is longer than {MAX_CHANNEL_NAME} characters")
        if len(c.unit) > MAX_UNIT:
            raise Invalid(f"the unit of channel {c.name!r} is longer than {MAX_UNIT} characters")


def _check_rig(session: Session, rig_id: int | None) -> None:
    if rig_id is not None and rig_repo.get(session, rig_id) is None:
        raise Invalid(f"rig_id {rig_id} does not exist")


def import_file(
    *,
    factory,
    path: Path,
    kind: str,
    tmp_dir: Path,
    max_bytes: int,
    limits: IngestLimits = DEFAULT_LIMITS,
    isolation: Isolation | None = None,
    **options: Any,
) -> tuple[Dataset | None, int | None]:
    """Store one local file as an upload is stored (``ddfs import``): copied to a spool file and
    hashed on the way, parsed and encoded with no transaction open (in a parse child with
    ``isolation``), then stored in one short write transaction, so that a slow parse never
    holds the store's write lock (SQLite has one for the whole database). Returns
    ``(dataset, None)``, or ``(None, id)`` when a dataset of ``kind`` already holds these bytes
    (then nothing is parsed). ``options`` are :func:`store_spooled`'s (``rig_id``, ``tags``, ``meta``, ...)."""
    _check_kind(kind)
    with path.open("rb") as stream:
        spooled = spool(stream, tmp_dir=tmp_dir, max_bytes=max_bytes)
    pending = None
    try:
        with session_scope(factory) as session:
            existing = repo.id_with_content(session, sha256=spooled.sha256, kind=kind)
        if existing is not None:
            return None, existing
        prepared, pending = prepare_upload(spooled=spooled, filename=path.name, kind=kind, meta=options.get("meta"),
                                           settings=options.get("settings"), limits=limits, isolation=isolation, tmp_dir=tmp_dir)
        with session_scope(factory, write=True) as session:
            existing = repo.id_with_content(session, sha256=spooled.sha256, kind=kind)  # stored meanwhile by another importer
            if existing is not None:
                return None, existing
            return store_spooled(session=session, spooled=spooled, filename=path.name, kind=kind, limits=limits,
                                 prepared=prepared, **options), None
    finally:
        if pending is not None:
            pending.close()
        spooled.path.unlink(missing_ok=True)


@dataclass(frozen=True)
class PreparedUpload:
    """An upload parsed and its channels encoded: everything but the database work. From a
    parse child, ``parsed`` is an outline and the payloads sit in the child's arrays file."""

    parsed: ParsedDataset | ParsedOutline
    encoded: list


def warm_up_parsing(*, wait: bool = False) -> None:
    """Start the parse children's fork server (see :func:`ddfs.ingest.isolated.warm_up`)."""
    warm_up(encode=repo.encode_channel, wait=wait)


class PendingParse:
    """An upload being parsed in a child process (bounded in memory and time) while it is
    still received into the spool file at ``path``: started at its first bytes, told the
    request as the form fields arrive, finished with :meth:`finish`. :meth:`close` ends the
    child and removes its arrays file (named after this process, so a crash leaves it to
    :func:`ddfs.services.spool.sweep`); call it once the upload is stored or refused.

    The child runs only while it holds one of the process's parse slots
    (:func:`ddfs.ingest.isolated.parse_slots`). When every slot is taken as the file begins,
    the parse starts once the file is whole and a slot is free (:meth:`finish` waits for one
    up to the parse's time limit: a 503 after it)."""

    def __init__(self, path: Path, *, filename: str, tmp_dir: Path, limits: IngestLimits, isolation: Isolation):
        fd, name = tempfile.mkstemp(dir=tmp_dir, prefix=spool_files.prefix(), suffix=".arrays")
        os.close(fd)
        self._arrays = Path(name)
        self.filename, self._path, self._limits, self._isolation = filename, path, limits, isolation
        self._slots = parse_slots(isolation)
        self._slot = self._slots.acquire(blocking=False)
        self._child: ParseChild | None = None
        try:
            if self._slot:
                self._child = self._start()
        except BaseException:
            self.close()
            raise

    def _start(self) -> ParseChild:
        return ParseChild(self._path, filename=self.filename, arrays_path=self._arrays, limits=self._limits, isolation=self._isolation,
                          encode=repo.encode_channel)

    def hint(self, *, kind: str | None, meta: dict[str, Any] | None, settings: dict[str, Any] | None = None) -> None:
        """The request as known so far (the fields sent before the file)."""
        if self._child is not None:
            self._child.hint(kind, meta, settings)

    def finish(self, *, spooled: Spooled, kind: str, meta: dict[str, Any] | None,
               settings: dict[str, Any] | None = None) -> PreparedUpload:
        """The whole file is spooled: wait for the parse; a bad file raises here."""
        _check_kind(kind)
        if spooled.size == 0:
            raise IngestError("Empty file", f"{self.filename!r} is empty (0 bytes)")
        if self._child is None:
            self._slot = self._slots.acquire(timeout=self._isolation.timeout_s)
            if not self._slot:
                raise IngestError("Server busy", f"no parse slot came free within {self._isolation.timeout_s:g} s "
                                  "(DDFS_PARSE_CONCURRENCY parses at once per server process); send the file again later", status=503)
            self._child = self._start()
        self._child.complete(spooled.size, kind, meta or {}, settings)
        try:
            result = self._child.result()
        finally:
            self._release()  # the child has ended: the next parse may start while this upload is stored
        _check_channels(result.outline.measurement)
        return PreparedUpload(result.outline, result.encoded)

    def _release(self) -> None:
        if self._slot:
            self._slot = False
            self._slots.release()

    def close(self) -> None:
        if self._child is not None:
            self._child.close()
        self._release()
        self._arrays.unlink(missing_ok=True)


def prepare_upload(
    *, spooled: Spooled, filename: str, kind: str, meta: dict[str, Any] | None = None, settings: dict[str, Any] | None = None,
    limits: IngestLimits = DEFAULT_LIMITS, isolation: Isolation | None = None, tmp_dir: Path | None = None,
) -> tuple[PreparedUpload, PendingParse | None]:
    """Parse a whole spooled upload and encode its channels, touching no database (so no write
    lock is held meanwhile); a bad file raises here. With ``isolation`` the parse runs in a
    child process bounded in memory and time, returned so that the caller closes it once the
    upload is stored (its payloads are in the child's file until then)."""
    _check_kind(kind)
    if spooled.size == 0:
        raise IngestError("Empty file", f"{filename!r} is empty (0 bytes)")
    if isolation is not None:
        pending = PendingParse(spooled.path, filename=filename, tmp_dir=tmp_dir or spooled.path.parent, limits=limits, isolation=isolation)
        try:
            return pending.finish(spooled=spooled, kind=kind, meta=meta, settings=settings), pending
        except BaseException:
            pending.close()
            raise
    parsed = parse_file(spooled.path, filename=filename, kind=kind, meta=meta or {}, settings=settings, limits=limits)
    _check_channels(parsed.measurement)
    # zstd and hashlib release the GIL: two threads encode two channels at once.
    with ThreadPoolExecutor(max_workers=2, thread_name_prefix="encode") as pool:
        encoded = list(pool.map(repo.encode_channel, (c.values for c in parsed.measurement.channels)))
    return PreparedUpload(parsed, encoded), None


def store_spooled(
    *,
    session: Session,
    spooled: Spooled,
    filename: str,
    kind: str,
    rig_id: int | None = None,
    name: str | None = None,
    tags: Sequence[str] = (),
    meta: dict[str, Any] | None = None,
    settings: dict[str, Any] | None = None,
    source_ids: Sequence[int] = (),
    source_job_id: int | None = None,
    limits: IngestLimits = DEFAULT_LIMITS,
    isolation: Isolation | None = None,
    prepared: PreparedUpload | None = None,
    import_recipe: dict[str, Any] | None = None,
) -> Dataset:
    """Store an upload already on disk (parsing it first unless ``prepared`` is given), then
    delete the spool file. Raises before anything is written when the file is bad, and the
    caller's transaction makes the store all-or-nothing. ``import_recipe`` (id, name, revision)
    is recorded in the dataset's ``meta.import_settings``."""
    pending = None
    try:
        _check_kind(kind)
        _check_rig(session, rig_id)
        _check_lengths(filename=filename, name=name)
        if prepared is None:
            prepared, pending = prepare_upload(spooled=spooled, filename=filename, kind=kind, meta=meta, settings=settings,
                                               limits=limits, isolation=isolation)
        parsed = prepared.parsed
        stored_meta = parsed.meta
        if import_recipe is not None:
            stored_meta = {**parsed.meta, "import_settings": {**parsed.meta.get("import_settings", {}), "recipe": import_recipe}}
        with spooled.path.open("rb") as original:
            blobs.put_file(session, original, sha256=spooled.sha256, size=spooled.size, codec="raw")
        return repo.create(
            session,
            kind=kind,
            name=name or Path(filename).name,
            fmt=parsed.format,
            original_filename=Path(filename).name,
            original=spooled.path,
            original_sha256=spooled.sha256,
            measurement=parsed.measurement,
            meta=stored_meta,
            warnings=parsed.warnings,
            rig_id=rig_id,
            tags=tags,
            source_ids=source_ids,
            source_job_id=source_job_id,
            encoded=prepared.encoded,
        )
    finally:
        if pending is not None:
            pending.close()
        spooled.path.unlink(missing_ok=True)


def refuse_if_stored(*, session: Session, sha256: str) -> None:
    """Conflict (409) naming every stored dataset whose original file has these bytes: an upload
    sent with ``duplicate=refuse`` (the browser's first try) stores nothing then, and the person
    is shown the datasets and asked whether to store the file again."""
    same = repo.with_content(session, sha256=sha256)
    if same:
        names = ", ".join(f"dataset {i} ({name}, {kind})" for i, name, kind in same)
        raise Conflict(f"this file is already stored as {names}; send duplicate=store to store it again",
                       errors=[{"field": "file", "message": "already stored", "dataset_id": i, "name": name, "kind": kind}
                               for i, name, kind in same])


def id_with_content(*, session: Session, sha256: str, kind: str) -> int | None:
    """A stored dataset of ``kind`` with these original bytes (``ddfs import`` skips it)."""
    return repo.id_with_content(session, sha256=sha256, kind=kind)


def list_page(*, session: Session, limit: int, offset: int, **filters: Any) -> tuple[list[repo.DatasetRecord], int]:
    """A page of datasets, read for display (:func:`dataset_out`); ``filters`` are the fields
    of :class:`ddfs.storage.datasets.DatasetFilter`."""
    return repo.list_records(session, repo.DatasetFilter(**filters), limit=limit, offset=offset)


def original_chunks(factory, sha256: str) -> Iterator[bytes]:
    """The stored original bytes, chunk by chunk, from a session of their own (a streamed
    response outlives the request's session)."""
    with factory() as s:
        yield from blobs.iter_bytes(s, sha256)


def get(*, session: Session, dataset_id: int) -> Dataset:
    ds = repo.get(session, dataset_id)
    if ds is None:
        raise NotFound(f"no dataset with id {dataset_id}")
    return ds


def with_channels(*, session: Session, dataset_id: int) -> Dataset:
    """:func:`get` for a read of the dataset's data: its channels loaded, not its tags and sources."""
    ds = repo.get_with_channels(session, dataset_id)
    if ds is None:
        raise NotFound(f"no dataset with id {dataset_id}")
    return ds


def read(*, session: Session, dataset_id: int) -> repo.DatasetRecord:
    """The dataset as read for display (:func:`dataset_out`), without the ORM's cost."""
    found = repo.record(session, dataset_id)
    if found is None:
        raise NotFound(f"no dataset with id {dataset_id}")
    return found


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
        for key in ("Z_g", "X_g"):
            value = merged.get(key)
            if value is not None and not is_finite_number(value):
                raise Invalid(f"meta.{key} must be a finite number in metres, got {value!r}")
        ds.meta = merged
        ds.z_g = merged.get("Z_g")
        ds.x_g = merged.get("X_g")
    if rig_id_set:
        _check_rig(session, rig_id)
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


def _json_floats(values: np.ndarray) -> list[float | None]:
    """JSON has no NaN/Inf: send them as null."""
    out = values.astype(float).tolist()
    if not np.isfinite(values).all():
        out = [v if np.isfinite(v) else None for v in out]
    return out


def _channel_names(values: Sequence[str], known: Sequence[str]) -> list[str]:
    """Each value is a channel name, or (for scripts) several joined by commas; a name that
    itself holds a comma ("force, N") is taken whole."""
    names: list[str] = []
    for value in values:
        if value in known:
            names.append(value)
        else:
            names.extend(part.strip() for part in value.split(",") if part.strip())
    return names


def series(*, session: Session, ds: Dataset, names: Sequence[str], start: int, stop: int, max_points: int) -> dict[str, Decimated]:
    """The named channels (stored or derived) over ``[start, stop)``, min/max-decimated to
    ``max_points`` each: read from a channel's stored overview when one of its levels is fine
    enough (a whole record or a coarse zoom), else from the decoded raw samples."""
    derived = derived_for(ds.kind, {c.name for c in ds.channels})
    stored = [n for n in names if n not in derived]
    out: dict[str, Decimated] = {}
    for name, overview in (repo.load_overviews(session, ds, stored) if overview_may_serve(start, stop, max_points) else {}).items():
        picked = from_overview(overview, start, stop, max_points)
        if picked is not None:
            out[name] = picked
    rest = [n for n in names if n not in out]
    raw = list(dict.fromkeys([n for n in rest if n not in derived] + [s for n in rest if n in derived for s in derived[n].sources]))
    # only the samples of the range, from the frames that hold them
    values = repo.load_channel_range(session, ds, raw, start, stop) if raw else {}
    for name in rest:
        array = derived[name].compute(values) if name in derived else values[name]
        picked = decimate(array, 0, stop - start, max_points)
        out[name] = Decimated(start, stop, picked.index + start, picked.values, picked.bucket_width)
    return {n: out[n] for n in names}


def check_channels(ds: Dataset, names: Sequence[str]) -> list[str]:
    """``names`` split (:func:`_channel_names`) and checked against the stored and derived channels."""
    known = [c.name for c in ds.channels] + list(derived_for(ds.kind, {c.name for c in ds.channels}))
    wanted = _channel_names(names, known)
    missing = [c for c in wanted if c not in known]
    if missing:
        raise Invalid(f"unknown channel(s) {', '.join(missing)}; the channels are: {', '.join(known)}")
    return wanted


def channel_data(
    *,
    session: Session,
    dataset_id: int,
    channels: Sequence[str] | None,
    start: int | None,
    stop: int | None,
    x_channel: str | None,
    x_min: float | None,
    x_max: float | None,
    max_points: int | None,
) -> dict[str, Any]:
    """Channel values over a range, min/max-decimated to ``max_points`` per channel."""
    ds = with_channels(session=session, dataset_id=dataset_id)
    stored = [c.name for c in ds.channels]
    derived = derived_for(ds.kind, set(stored))
    known = stored + list(derived)
    wanted = _channel_names(channels, known) if channels else stored
    missing = [c for c in wanted if c not in known]
    if missing:
        raise Invalid(f"unknown channel(s) {', '.join(missing)}; the channels are: {', '.join(known)}")
    if x_channel is not None and x_channel not in known:
        raise Invalid(f"unknown x channel {x_channel!r}; the channels are: {', '.join(known)}")
    limit = MAX_POINTS_DEFAULT if max_points is None else max_points
    if limit != FULL_RESOLUTION and not 4 <= limit <= MAX_POINTS_LIMIT:
        raise Invalid(f"max_points must be between 4 and {MAX_POINTS_LIMIT}, or 0 for every sample, got {limit}")
    n = ds.n_samples
    lo = 0 if start is None else start
    hi = n if stop is None else stop
    if lo < 0 or hi > n or lo > hi:
        raise Invalid(f"start/stop must satisfy 0 <= start <= stop <= {n}, got start={lo}, stop={hi}")
    full = limit == FULL_RESOLUTION
    if x_channel is None and x_min is None and x_max is None:
        if full:
            limit = _full_resolution(ds.id, lo, hi, len(wanted))
        return _by_index(session=session, ds=ds, wanted=wanted, derived=derived, lo=lo, hi=hi, limit=limit)
    to_load = list(dict.fromkeys(wanted + ([x_channel] if x_channel else [])))
    sources = [s for name in to_load if name in derived for s in derived[name].sources]
    values = repo.load_channels(session, ds, list(dict.fromkeys([n for n in to_load if n not in derived] + sources)))
    for name in to_load:
        if name in derived:
            values[name] = derived[name].compute(values)
    if (x_min is not None or x_max is not None):
        if x_channel is None:
            raise Invalid("x_min/x_max need x (the channel they refer to, e.g. x=time)")
        xs = values[x_channel]
        if x_min is not None:
            lo = max(lo, int(np.searchsorted(xs, x_min, side="left")))
        if x_max is not None:
            hi = min(hi, int(np.searchsorted(xs, x_max, side="right")))
        hi = max(hi, lo)
    if full:
        limit = _full_resolution(ds.id, lo, hi, len(wanted))
    units = {c.name: c.unit for c in ds.channels if c.name in to_load} | {n: d.unit for n, d in derived.items() if n in to_load}
    decimated = (hi - lo) > limit
    out: dict[str, Any] = {
        "dataset_id": ds.id, "start": lo, "stop": hi, "decimated": decimated, "units": units,
        "channels": {}, "index": {} if decimated else None, "x": {} if x_channel else None, "x_channel": x_channel,
    }
    for name in wanted:
        seg = values[name][lo:hi]
        idx = minmax_indices(seg, limit) if decimated else None
        picked = seg[idx] if idx is not None else seg
        out["channels"][name] = _json_floats(picked)
        if idx is not None:
            out["index"][name] = (idx + lo).tolist()
        if x_channel:
            xs = values[x_channel][lo:hi]
            out["x"][name] = _json_floats(xs[idx] if idx is not None else xs)
    return out


def _full_resolution(dataset_id: int, lo: int, hi: int, n_channels: int) -> int:
    """The ``max_points`` that keeps every sample of ``[lo, hi)``, or Invalid when the JSON
    answer would hold more than :data:`FULL_RESOLUTION_LIMIT` values."""
    values = (hi - lo) * n_channels
    if values > FULL_RESOLUTION_LIMIT:
        raise Invalid(f"every sample of {n_channels} channel(s) over {hi - lo} samples is {values} values, more than the "
                      f"{FULL_RESOLUTION_LIMIT} a JSON answer holds; take a narrower range, fewer channels, or the whole "
                      f"record as Parquet (GET /api/v1/datasets/{dataset_id}/parquet)")
    return max(hi - lo, 4)


def _by_index(*, session: Session, ds: Dataset, wanted: list[str], derived: dict, lo: int, hi: int, limit: int) -> dict[str, Any]:
    """:func:`channel_data` of a range of sample indices, through :func:`series` (overviews)."""
    picked = series(session=session, ds=ds, names=wanted, start=lo, stop=hi, max_points=limit)
    units = {c.name: c.unit for c in ds.channels if c.name in wanted} | {n: d.unit for n, d in derived.items() if n in wanted}
    decimated = any(d.bucket_width for d in picked.values())
    return {
        "dataset_id": ds.id, "decimated": decimated, "units": units, "x": None, "x_channel": None,
        # an overview widens the range to its bucket edges: the answer says the range it covers
        "start": min((d.start for d in picked.values()), default=lo), "stop": max((d.stop for d in picked.values()), default=hi),
        "channels": {n: _json_floats(d.values) for n, d in picked.items()},
        "index": {n: d.index.tolist() for n, d in picked.items()} if decimated else None,
    }


def original_file(*, session: Session, dataset_id: int) -> Dataset:
    """The dataset whose original bytes :func:`original_chunks` streams; one with no original
    (made by a job, ``sha256`` None) is checked for :func:`csv_chunks` instead."""
    ds = get(session=session, dataset_id=dataset_id)
    if ds.sha256 is None:
        _check_one_length(ds)
    return ds


#: Rows a dataset's CSV reads at a time: whole frames of the channels' codec, so that each is
#: decompressed once; written :data:`CSV_WRITE_ROWS` at a time, so that the text in memory stays
#: a few MB whatever the record's length.
CSV_READ_ROWS = 2 * arrays.FRAME_SAMPLES
CSV_WRITE_ROWS = 8192


def _check_one_length(ds: Dataset) -> None:
    lengths = {c.name: c.length for c in ds.channels}
    if len(set(lengths.values())) > 1:
        raise Conflict(f"the channels of dataset {ds.id} differ in length ({lengths}); a CSV table needs one row count: "
                       "read them through /data")


def csv_file(*, session: Session, dataset_id: int) -> Dataset:
    """The dataset whose channels :func:`csv_chunks` writes as CSV (404, or 409 when they
    differ in length), checked before a response starts."""
    ds = with_channels(session=session, dataset_id=dataset_id)
    _check_one_length(ds)
    return ds


def csv_chunks(factory, dataset_id: int) -> Iterator[bytes]:
    """The dataset's channels as CSV (``name [unit]`` headers, SI; the one CSV writer,
    :func:`ddfs.ingest.csv_writer.column_blocks_csv`),
    produced a block of rows at a time from a session of its own (a streamed response outlives
    the request's session)."""
    with factory() as s:
        ds = repo.get_with_channels(s, dataset_id)
        if ds is None:  # deleted since the request was checked
            return
        names = [c.name for c in ds.channels]
        rows = ds.channels[0].length if ds.channels else 0

        def blocks() -> Iterator[list[np.ndarray]]:
            for start in range(0, rows, CSV_READ_ROWS):
                values = repo.load_channel_range(s, ds, names, start, min(rows, start + CSV_READ_ROWS))
                read = len(values[names[0]])
                for lo in range(0, read, CSV_WRITE_ROWS):
                    yield [values[n][lo:lo + CSV_WRITE_ROWS] for n in names]

        yield from column_blocks_csv(csv_header(ds.channels), blocks())
