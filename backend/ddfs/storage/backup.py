"""Whole-database backup as one zip file, restorable into any supported database.

Layout of the archive::

    manifest.json             format version, source dialect, migration revision, row counts,
                              and the entries that hold each table's rows
    tables/<table>.jsonl      one JSON object per row, in primary-key order; a table whose rows
    tables/<table>.<k>.jsonl  pass the entry limit goes on in further parts (k = 1, 2, ...)
    binary/<table>/<n>        the value of a binary column (blobs can be hundreds of MB, so
                              they never pass through JSON/base64)

What an export writes, a restore with the same limits reads (:class:`BackupLimits`): each
entry at most ``max_entry_bytes`` (a table's rows are split into parts before they pass it),
each row at most :data:`MAX_ROW_BYTES`, all entries together at most ``max_total_bytes``. An
export that cannot keep to them is refused, naming the row, instead of writing a backup that
will not restore. A restore also refuses an archive whose entries declare more than
:data:`MAX_INFLATION` times its own size (an export is stored, not compressed), a binary entry
named by two rows (one entry of 256 MiB named by 8 chunk rows turned a 262 kB zip into a
2 GiB database), and any blob whose chunks do not hash to its sha256.

Rows are written and restored through SQLAlchemy Core with the models' column types, so a
SQLite backup restores into PostgreSQL and back.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable

from sqlalchemy import DateTime, Integer, LargeBinary, func, insert, select, text, update
from sqlalchemy.engine import Engine
from sqlalchemy.exc import ArgumentError, StatementError
from sqlalchemy.orm import Session

from ddfs.ingest.validate import non_finite_at
from ddfs.storage.database import BINARY_RESULTS
from ddfs.storage.migrate import current_revision
from ddfs.storage.models import Base, Blob, BlobChunk, Job, StudyBatch
from ddfs.storage.queue import defer_in_transaction

#: 2: a table's rows may be split over several entries, listed in the manifest ("parts").
FORMAT_VERSION = 2
READABLE_FORMATS = (1, 2)
#: Rows an export fetches at a time: a blob chunk row holds up to 1 MiB.
EXPORT_ROWS_PER_FETCH = 16
#: Longest row document (one line of a ``tables/*.jsonl`` entry); binary values are entries of
#: their own, so a row is a few kB (a dataset's ``meta`` at most DDFS_MAX_META_KB, a job's
#: result a few MB).
MAX_ROW_BYTES = 64 * 2**20
#: What a restore's entries may declare, together, per byte of the archive. An export stores
#: its entries uncompressed (about 1x); a zip re-packed with deflate shrinks JSON rows 5-10x.
MAX_INFLATION = 32


@dataclass(frozen=True)
class BackupLimits:
    """The bounds an export keeps to and a restore enforces (``DDFS_MAX_DECODED_MB`` per entry,
    ``DDFS_MAX_RESTORE_GB`` in all)."""

    max_entry_bytes: int = 2**30
    max_total_bytes: int = 256 * 2**30

    @classmethod
    def from_settings(cls, settings) -> "BackupLimits":
        return cls(max_entry_bytes=int(settings.max_decoded_mb * 2**20), max_total_bytes=int(settings.max_restore_gb * 2**30))


class ExportError(RuntimeError):
    pass


def _tables():
    return list(Base.metadata.sorted_tables)  # parents before children


def _row_name(table, row) -> str:
    return f"{table.name} " + ", ".join(f"{c.name}={row[c.name]!r}" for c in table.primary_key.columns)


def export_database(engine: Engine, path: Path, *, progress: Callable[[str], None] = lambda _: None,
                    limits: BackupLimits = BackupLimits()) -> dict[str, int]:
    """Write the whole database to ``path`` as an archive that :func:`restore_database` with the
    same ``limits`` accepts, or raise :class:`ExportError` (and leave no file) if it cannot be."""
    try:
        return _export(engine, path, progress=progress, limits=limits)
    except BaseException:
        path.unlink(missing_ok=True)
        raise


def _export(engine: Engine, path: Path, *, progress: Callable[[str], None], limits: BackupLimits) -> dict[str, int]:
    counts: dict[str, int] = {}
    parts: dict[str, list[str]] = {}
    budget = _Budget(limits.max_total_bytes)
    # One snapshot for every table: on PostgreSQL a REPEATABLE READ transaction, so rows
    # added while the export runs cannot appear without the blobs they point at.
    options = {"isolation_level": "REPEATABLE READ"} if engine.dialect.name == "postgresql" else {}
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf, \
            engine.connect().execution_options(**options) as conn, conn.begin():
        for table in _tables():
            counts[table.name], names = _export_table(zf, conn, table, limits, budget)
            parts[table.name] = names
            progress(f"{table.name}: {counts[table.name]} rows" + (f" in {len(names)} parts" if len(names) > 1 else ""))
        manifest = {
            "format": FORMAT_VERSION,
            "source_dialect": engine.dialect.name,
            "migration": current_revision(engine),
            "exported_at": datetime.now().astimezone().isoformat(),
            "counts": counts,
            "parts": parts,
        }
        document = json.dumps(manifest, indent=2).encode()
        budget.count(len(document), "the manifest")
        zf.writestr("manifest.json", document)
    return counts


class _Budget:
    """The bytes an export has written so far, against the total a restore accepts."""

    def __init__(self, max_total_bytes: int):
        self.max_total_bytes = max_total_bytes
        self.total = 0

    def count(self, n_bytes: int, what: str) -> None:
        self.total += n_bytes
        if self.total > self.max_total_bytes:
            raise ExportError(f"the export passes {self.max_total_bytes / 2**30:g} GiB at {what}: a restore would refuse it "
                              "(DDFS_MAX_RESTORE_GB; raise it where the export is restored as well)")


class _RowEntries:
    """A table's rows as zip entries of at most ``max_entry_bytes``: ``tables/<table>.jsonl``, then
    ``tables/<table>.<k>.jsonl``. A zip takes one entry at a time, so the rows go to a spool file
    while the binary entries they point at are written, and the spool becomes an entry when the
    next row would pass the limit, and at the end."""

    def __init__(self, zf: zipfile.ZipFile, table_name: str, max_entry_bytes: int):
        self.zf, self.table_name, self.max_entry_bytes = zf, table_name, max_entry_bytes
        self.names: list[str] = []
        self.spool = tempfile.TemporaryFile()

    def write(self, line: bytes) -> None:
        if self.spool.tell() + len(line) > self.max_entry_bytes:
            self.flush()
        self.spool.write(line)

    def flush(self) -> None:
        self.spool.seek(0)
        name = f"tables/{self.table_name}.jsonl" if not self.names else f"tables/{self.table_name}.{len(self.names)}.jsonl"
        with self.zf.open(name, "w", force_zip64=True) as entry:
            shutil.copyfileobj(self.spool, entry)
        self.names.append(name)
        self.spool.close()
        self.spool = tempfile.TemporaryFile()

    def close(self) -> None:
        self.spool.close()


def _export_table(zf: zipfile.ZipFile, conn, table, limits: BackupLimits, budget: _Budget) -> tuple[int, list[str]]:
    """Write one table's rows (and their binary entries) into the archive: the number of rows
    and the names of the entries that hold them."""
    binary_cols = [c.name for c in table.columns if isinstance(c.type, LargeBinary)]
    entries = _RowEntries(zf, table.name, limits.max_entry_bytes)
    n = 0
    try:
        # Streamed from a server-side cursor, a few rows at a time, and bytes in binary
        # form: psycopg's default cursor holds a whole result client-side, and a bytea
        # in text form is hex, twice its size (200 MB of blobs took 511 MB peak RSS to
        # export from PostgreSQL; the blobs of a campaign would not fit in memory).
        rows = conn.execute(select(table).order_by(*table.primary_key.columns).execution_options(
            stream_results=True, yield_per=EXPORT_ROWS_PER_FETCH, **({BINARY_RESULTS: True} if binary_cols else {})))
        for row in rows.mappings():
            line = _row_line(zf, table, row, n, binary_cols, limits, budget)
            budget.count(len(line), f"a row of {table.name}")
            entries.write(line)
            n += 1
        entries.flush()
    finally:
        entries.close()
    return n, entries.names


def _row_line(zf: zipfile.ZipFile, table, row, n: int, binary_cols: list[str], limits: BackupLimits,
              budget: _Budget) -> bytes:
    """Row ``n`` of ``table`` as one JSON line: each binary value written to its own entry
    ``binary/<table>/<n>.<column>`` and named in the line, times in UTC ISO 8601."""
    doc: dict[str, Any] = {}
    for key, value in row.items():
        if key in binary_cols:
            if len(value) > limits.max_entry_bytes:
                raise ExportError(f"{_row_name(table, row)}: its {key} of {len(value) / 2**20:.1f} MiB is over the "
                                  f"limit of {limits.max_entry_bytes / 2**20:g} MiB per entry a restore accepts "
                                  "(DDFS_MAX_DECODED_MB)")
            entry = f"binary/{table.name}/{n}.{key}"
            budget.count(len(value), entry)
            with zf.open(entry, "w", force_zip64=True) as bout:
                bout.write(value)
            doc[key] = {"$binary": entry}
        elif isinstance(value, datetime):
            # SQLite hands back naive times; they were stored as UTC.
            doc[key] = (value if value.tzinfo else value.replace(tzinfo=timezone.utc)).isoformat()
        else:
            doc[key] = value
    line = json.dumps(doc, separators=(",", ":")).encode() + b"\n"
    if len(line) > min(MAX_ROW_BYTES, limits.max_entry_bytes):
        raise ExportError(f"{_row_name(table, row)} is {len(line) / 2**20:.1f} MiB as JSON; a restore accepts rows "
                          f"of at most {min(MAX_ROW_BYTES, limits.max_entry_bytes) / 2**20:g} MiB "
                          f"(DDFS_MAX_DECODED_MB, and never over {MAX_ROW_BYTES // 2**20} MiB)")
    return line


class RestoreError(RuntimeError):
    pass


def _check_entries(zf: zipfile.ZipFile, archive_bytes: int, limits: BackupLimits) -> None:
    """Refuse, before reading any, an archive whose entries declare more than the limits.

    zipfile stops inflating an entry at its declared size (and then checks the CRC), so the
    declared sizes bound what the restore can be made to decompress; and since no entry may
    be read twice (:class:`_Entries`), their sum bounds what it writes.
    """
    total = 0
    for info in zf.infolist():
        if info.file_size > limits.max_entry_bytes:
            raise RestoreError(f"entry {info.filename!r} declares {info.file_size / 2**20:.0f} MiB; at most "
                               f"{limits.max_entry_bytes / 2**20:.0f} MiB per entry are accepted (DDFS_MAX_DECODED_MB)")
        total += info.file_size
    if total > limits.max_total_bytes:
        raise RestoreError(f"the entries declare {total / 2**30:.2f} GiB in all; at most {limits.max_total_bytes / 2**30:g} GiB "
                           "are restored (DDFS_MAX_RESTORE_GB)")
    if total > MAX_INFLATION * max(archive_bytes, 2**20):
        raise RestoreError(f"the entries declare {total / 2**20:.0f} MiB in an archive of {archive_bytes / 2**20:.1f} MiB, more "
                           f"than {MAX_INFLATION} times its size: not a DDFS Lab export (which stores its entries uncompressed)")


class _Entries:
    """The archive's binary entries, each handed out once: an entry named by two rows would
    let a small archive write its bytes many times over."""

    def __init__(self, zf: zipfile.ZipFile):
        self.zf, self.used = zf, set()

    def read(self, name: str, *, where: str) -> bytes:
        if not isinstance(name, str) or not name.startswith("binary/"):
            raise RestoreError(f"{where} names {name!r}, not a binary entry: not a DDFS Lab export")
        if name in self.used:
            raise RestoreError(f"{where} names the entry {name!r} that another row named already: not a DDFS Lab export "
                               "(each binary value is an entry of its own)")
        self.used.add(name)
        return self.zf.read(name)


class _ChunkCheck:
    """Each blob's chunks, as they are restored in (sha256, seq) order, hashed and measured
    against its row: a chunk altered, lost or added is refused."""

    def __init__(self, conn):
        self.expected = {sha: (size, n) for sha, size, n in conn.execute(select(Blob.sha256, Blob.size, Blob.n_chunks))}
        self.done: set[str] = set()
        self.sha: str | None = None

    def _close(self) -> None:
        if self.sha is None:
            return
        size, n = self.expected[self.sha]
        if (self.hasher.hexdigest(), self.size, self.seq + 1) != (self.sha, size, n):
            raise RestoreError(f"blob {self.sha}: its {self.seq + 1} chunks of {self.size} bytes hash to {self.hasher.hexdigest()}, "
                               f"not to the blob's sha256 ({n} chunks of {size} bytes expected): the archive is damaged")
        self.done.add(self.sha)
        self.sha = None

    def add(self, doc: dict[str, Any]) -> None:
        sha, seq, data = doc.get("sha256"), doc.get("seq"), doc.get("data")
        if not isinstance(data, bytes) or not isinstance(seq, int) or sha not in self.expected:
            raise RestoreError(f"a blob chunk row ({sha!r}, {seq!r}) does not belong to a restored blob: not a DDFS Lab export")
        if sha != self.sha:
            self._close()
            if sha in self.done:
                raise RestoreError(f"blob {sha}: its chunks are not in order: not a DDFS Lab export")
            self.sha, self.hasher, self.size, self.seq = sha, hashlib.sha256(), 0, -1
        if seq != self.seq + 1:
            raise RestoreError(f"blob {sha}: chunk {seq} follows chunk {self.seq}: the archive is damaged")
        self.hasher.update(data)
        self.size += len(data)
        self.seq = seq

    def finish(self) -> None:
        self._close()
        missing = [sha for sha, (_, n) in self.expected.items() if n and sha not in self.done]
        if missing:
            raise RestoreError(f"{len(missing)} blobs have no chunks in the archive (first: {missing[0]}): the archive is damaged")


def restore_database(engine: Engine, path: Path, *, progress: Callable[[str], None] = lambda _: None, batch: int = 500,
                     limits: BackupLimits = BackupLimits()) -> dict[str, int]:
    """Load a backup into an empty database that is migrated to the backup's revision.

    Every problem with the archive (not a zip, entries over ``limits``, a row over
    :data:`MAX_ROW_BYTES`, bad JSON, NaN or inf in any column, a binary entry named twice, a
    blob whose chunks do not hash to it) is a :class:`RestoreError` and nothing is restored.
    """
    try:
        return _restore(engine, path, progress=progress, batch=batch, limits=limits)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError) as exc:
        raise RestoreError(f"{path} is not a readable zip archive: {exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RestoreError(f"{path} holds a row that is not valid JSON: {exc}") from None
    except KeyError as exc:
        raise RestoreError(f"{path} names an entry it does not hold ({exc}): not a complete DDFS Lab export") from None
    except (StatementError, ArgumentError) as exc:
        raise RestoreError(f"{path} holds rows that do not fit this database's tables: {str(exc).splitlines()[0]}") from None


def _parts(manifest: dict[str, Any], table: str, zf: zipfile.ZipFile) -> list[str]:
    if manifest["format"] == 1:
        name = f"tables/{table}.jsonl"
        return [name] if name in zf.namelist() else []
    names = manifest.get("parts", {}).get(table, [])
    if not isinstance(names, list) or not all(isinstance(n, str) and n.startswith(f"tables/{table}.") for n in names) \
            or len(set(names)) != len(names):
        raise RestoreError(f"the manifest's parts of {table} are not a list of its own entries: not a DDFS Lab export")
    return names


def _restore(engine: Engine, path: Path, *, progress: Callable[[str], None], batch: int, limits: BackupLimits) -> dict[str, int]:
    with zipfile.ZipFile(path) as zf:
        _check_entries(zf, path.stat().st_size, limits)
        try:
            manifest = json.loads(zf.read("manifest.json"))
        except KeyError:
            raise RestoreError(f"{path} is not a DDFS Lab backup (no manifest.json)") from None
        if not isinstance(manifest, dict) or manifest.get("format") not in READABLE_FORMATS:
            found = manifest.get("format") if isinstance(manifest, dict) else None
            raise RestoreError(f"backup format {found} is not supported (this build reads "
                               f"{', '.join(map(str, READABLE_FORMATS))})")
        target_rev = current_revision(engine)
        if manifest.get("migration") != target_rev:
            raise RestoreError(
                f"the backup is at migration {manifest.get('migration')}, the target database at {target_rev}; "
                "run `ddfs migrate` on a database of the same version"
            )
        entries = _Entries(zf)
        counts: dict[str, int] = {}
        with engine.begin() as conn:
            for table in _tables():
                if conn.execute(select(func.count()).select_from(table)).scalar():
                    raise RestoreError(f"the target database is not empty (table {table.name} has rows); restore into an empty one")
            for table in _tables():
                dt_cols = {c.name for c in table.columns if isinstance(c.type, DateTime)}
                # Only a binary column's value is a reference to an entry: a JSON column's document
                # (a dataset's meta) may hold anything, {"$binary": ...} included.
                binary_cols = {c.name for c in table.columns if isinstance(c.type, LargeBinary)}
                chunks = _ChunkCheck(conn) if table is BlobChunk.__table__ else None
                columns = {c.name for c in table.columns}
                rows: list[dict[str, Any]] = []
                n = 0
                for name in _parts(manifest, table.name, zf):
                    with zf.open(name) as f:
                        while line := f.readline(MAX_ROW_BYTES + 1):
                            if len(line) > MAX_ROW_BYTES:
                                raise RestoreError(f"a row of {name} is longer than {MAX_ROW_BYTES // 2**20} MiB: not a DDFS Lab export")
                            doc = _row(line, where=f"row {n + 1} of {table.name}")
                            if not isinstance(doc, dict):
                                raise RestoreError(f"a line of {name} is not a JSON object: not a DDFS Lab export")
                            _check_columns(doc, columns, where=f"row {n + 1} of {table.name}")
                            for key, value in doc.items():
                                if key in binary_cols and isinstance(value, dict) and "$binary" in value and len(value) == 1:
                                    doc[key] = entries.read(value["$binary"], where=f"row {n + 1} of {table.name}")
                                elif key in dt_cols and isinstance(value, str):
                                    doc[key] = _time(value, where=f"row {n + 1} of {table.name}", column=key)
                            if chunks is not None:
                                chunks.add(doc)
                            rows.append(doc)
                            n += 1
                            # Binary rows can be large: flush them one by one.
                            if len(rows) >= batch or any(isinstance(v, bytes) for v in doc.values()):
                                conn.execute(insert(table), rows)
                                rows = []
                if rows:
                    conn.execute(insert(table), rows)
                if chunks is not None:
                    chunks.finish()
                counts[table.name] = n
                progress(f"{table.name}: {n} rows")
            _forget_tasks(conn)
            if engine.dialect.name == "postgresql":
                _reset_sequences(conn)
                _requeue_unfinished(conn)
    return counts


class _NotFinite(Exception):
    """json.loads met NaN, Infinity or -Infinity (its ``parse_constant``), or a number beyond a
    float's range (its ``parse_float``)."""


def _not_finite(constant: str) -> float:
    raise _NotFinite(constant)


def _finite_float(number: str) -> float:
    """A JSON number as a float; one beyond a float's range (1e400) is no finite number either:
    json.loads reads it as inf, whatever ``parse_constant`` says of the constants."""
    value = float(number)
    if not math.isfinite(value):
        raise _NotFinite(f"{number} ({value} as a float)")
    return value


def _row(line: bytes, *, where: str) -> Any:
    """One line of a table's entry, as strict JSON: json.loads takes NaN, Infinity and -Infinity,
    and reads a number beyond a float's range (1e400) as inf, and a store at this migration holds
    none, in a float column (0010: NULL where there is no number) or in a JSON document (SQLite
    would keep text no strict JSON reader takes, PostgreSQL refuses it with a database error).
    Refused here, naming the column, for every column at once."""
    try:
        return json.loads(line, parse_constant=_not_finite, parse_float=_finite_float)
    except _NotFinite as exc:
        doc = json.loads(line)  # read again with the constants (and inf), only to name the column that holds one
        columns = [k for k, v in doc.items() if non_finite_at(v, k) is not None] if isinstance(doc, dict) else []
        raise RestoreError(f"{where}: {f'its {columns[0]}' if columns else 'it'} holds {exc.args[0]}, not a finite number "
                           "(none is stored: NULL where there is no number); not a DDFS Lab export of this version") from None


def _check_columns(doc: dict[str, Any], columns: set[str], *, where: str) -> None:
    """An export writes every column of every row (:func:`_row_line`), and the backup's migration
    is the target's, so a row with other keys was not written by this build: refused, naming
    them, rather than inserted with the unknown keys dropped (SQLAlchemy's executemany takes the
    first row's keys) or its missing columns left to a default the source never had."""
    unknown, missing = sorted(set(doc) - columns), sorted(columns - set(doc))
    if unknown or missing:
        said = "; ".join(part for part in (f"columns this database does not have: {', '.join(unknown)}" if unknown else "",
                                           f"no value for {', '.join(missing)}" if missing else "") if part)
        raise RestoreError(f"{where}: {said}; not a DDFS Lab export of this version")


def _time(value: str, *, where: str, column: str) -> datetime:
    try:
        return datetime.fromisoformat(value)
    except ValueError:
        raise RestoreError(f"{where}: its {column} {value[:40]!r} is not an ISO 8601 time: not a DDFS Lab export") from None


def _forget_tasks(conn) -> None:
    """The study batches' task ids name tasks of the exporting server's queue, which the backup
    does not hold: here they would name whatever task got that id, and the end of a batch's job
    would cancel it. The job's next attempt plans its unfinished batches again, with tasks."""
    conn.execute(update(StudyBatch).where(StudyBatch.task_id.is_not(None)).values(task_id=None))


def _requeue_unfinished(conn) -> None:
    """Jobs that were queued or running in the backup get a task on this server's queue (the
    task engine's own tables are not part of a backup)."""
    session = Session(bind=conn)
    ids = session.scalars(select(Job.id).where(Job.status.in_(("queued", "running")))).all()
    session.execute(text("UPDATE jobs SET status = 'queued', worker_id = NULL WHERE status = 'running'"))
    for job_id in ids:
        defer_in_transaction(session, job_id)


def _reset_sequences(conn) -> None:
    """Explicit ids were inserted; move each serial sequence past them."""
    for table in _tables():
        pk = list(table.primary_key.columns)
        if len(pk) == 1 and isinstance(pk[0].type, Integer) and pk[0].autoincrement in (True, "auto"):
            conn.execute(
                text(
                    f"SELECT setval(pg_get_serial_sequence('{table.name}', '{pk[0].name}'), "
                    f"COALESCE((SELECT MAX({pk[0].name}) FROM {table.name}), 0) + 1, false)"
                )
            )
