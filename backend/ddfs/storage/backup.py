"""Whole-database backup as one zip file, restorable into any supported database.

Layout of the archive::

    manifest.json             format version, source dialect, migration revision, row counts
    tables/<table>.jsonl      one JSON object per row, in primary-key order
    binary/<table>/<n>        the value of a binary column (blobs can be hundreds of MB, so
                              they never pass through JSON/base64)

Rows are written and restored through SQLAlchemy Core with the models' column types, so a
SQLite backup restores into PostgreSQL and back.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import zipfile
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable

from sqlalchemy import DateTime, Integer, LargeBinary, func, insert, select, text
from sqlalchemy.engine import Engine
from sqlalchemy.exc import ArgumentError, StatementError
from sqlalchemy.orm import Session

from ddfs.storage.database import BINARY_RESULTS
from ddfs.storage.migrate import current_revision
from ddfs.storage.models import Base, Job
from ddfs.storage.queue import defer_in_transaction

FORMAT_VERSION = 1
#: Rows an export fetches at a time: a blob chunk row holds up to 1 MiB.
EXPORT_ROWS_PER_FETCH = 16


def _tables():
    return list(Base.metadata.sorted_tables)  # parents before children


def export_database(engine: Engine, path: Path, *, progress: Callable[[str], None] = lambda _: None) -> dict[str, int]:
    counts: dict[str, int] = {}
    # One snapshot for every table: on PostgreSQL a REPEATABLE READ transaction, so rows
    # added while the export runs cannot appear without the blobs they point at.
    options = {"isolation_level": "REPEATABLE READ"} if engine.dialect.name == "postgresql" else {}
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf, \
            engine.connect().execution_options(**options) as conn, conn.begin():
        for table in _tables():
            binary_cols = [c.name for c in table.columns if isinstance(c.type, LargeBinary)]
            order = list(table.primary_key.columns)
            n = 0
            # A zip takes one entry at a time: rows go to a spool file while the binary
            # entries they point at are written, then the rows become their own entry.
            with tempfile.TemporaryFile() as out:
                # Streamed from a server-side cursor, a few rows at a time, and bytes in binary
                # form: psycopg's default cursor holds a whole result client-side, and a bytea
                # in text form is hex, twice its size (200 MB of blobs took 511 MB peak RSS to
                # export from PostgreSQL; the blobs of a campaign would not fit in memory).
                rows = conn.execute(select(table).order_by(*order).execution_options(
                    stream_results=True, yield_per=EXPORT_ROWS_PER_FETCH, **({BINARY_RESULTS: True} if binary_cols else {})))
                for row in rows.mappings():
                    doc: dict[str, Any] = {}
                    for key, value in row.items():
                        if key in binary_cols:
                            entry = f"binary/{table.name}/{n}.{key}"
                            with zf.open(entry, "w", force_zip64=True) as bout:
                                bout.write(value)
                            doc[key] = {"$binary": entry}
                        elif isinstance(value, datetime):
                            # SQLite hands back naive times; they were stored as UTC.
                            doc[key] = (value if value.tzinfo else value.replace(tzinfo=timezone.utc)).isoformat()
                        else:
                            doc[key] = value
                    out.write(json.dumps(doc, separators=(",", ":")).encode() + b"\n")
                    n += 1
                out.seek(0)
                with zf.open(f"tables/{table.name}.jsonl", "w", force_zip64=True) as entry:
                    shutil.copyfileobj(out, entry)
            counts[table.name] = n
            progress(f"{table.name}: {n} rows")
        manifest = {
            "format": FORMAT_VERSION,
            "source_dialect": engine.dialect.name,
            "migration": current_revision(engine),
            "exported_at": datetime.now().astimezone().isoformat(),
            "counts": counts,
        }
        zf.writestr("manifest.json", json.dumps(manifest, indent=2))
    return counts


class RestoreError(RuntimeError):
    pass


#: Longest row document (one line of a ``tables/*.jsonl`` entry); binary values are entries of
#: their own, so a row is a few kB (a job result at most a few MB).
MAX_ROW_BYTES = 64 * 2**20


def _check_entries(zf: zipfile.ZipFile, *, max_entry_bytes: int) -> None:
    """Refuse, before reading any, an archive whose entries declare more than the limit.

    zipfile stops inflating an entry at its declared size (and then checks the CRC), so the
    declared sizes bound what the restore can be made to decompress.
    """
    for info in zf.infolist():
        if info.file_size > max_entry_bytes:
            raise RestoreError(f"entry {info.filename!r} declares {info.file_size / 2**20:.0f} MiB; at most "
                               f"{max_entry_bytes / 2**20:.0f} MiB per entry are accepted (DDFS_MAX_DECODED_MB)")


def restore_database(engine: Engine, path: Path, *, progress: Callable[[str], None] = lambda _: None, batch: int = 500,
                     max_entry_bytes: int = 2**30) -> dict[str, int]:
    """Load a backup into an empty database that is migrated to the backup's revision.

    Every problem with the archive (not a zip, an entry over ``max_entry_bytes``, a row over
    :data:`MAX_ROW_BYTES`, bad JSON) is a :class:`RestoreError` and nothing is restored.
    """
    try:
        return _restore(engine, path, progress=progress, batch=batch, max_entry_bytes=max_entry_bytes)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError) as exc:
        raise RestoreError(f"{path} is not a readable zip archive: {exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RestoreError(f"{path} holds a row that is not valid JSON: {exc}") from None
    except KeyError as exc:
        raise RestoreError(f"{path} names an entry it does not hold ({exc}): not a complete DDFS Lab export") from None
    except (StatementError, ArgumentError) as exc:
        raise RestoreError(f"{path} holds rows that do not fit this database's tables: {str(exc).splitlines()[0]}") from None


def _restore(engine: Engine, path: Path, *, progress: Callable[[str], None], batch: int, max_entry_bytes: int) -> dict[str, int]:
    with zipfile.ZipFile(path) as zf:
        _check_entries(zf, max_entry_bytes=max_entry_bytes)
        try:
            manifest = json.loads(zf.read("manifest.json"))
        except KeyError:
            raise RestoreError(f"{path} is not a DDFS Lab backup (no manifest.json)") from None
        if manifest.get("format") != FORMAT_VERSION:
            raise RestoreError(f"backup format {manifest.get('format')} is not supported (this build reads {FORMAT_VERSION})")
        target_rev = current_revision(engine)
        if manifest.get("migration") != target_rev:
            raise RestoreError(
                f"the backup is at migration {manifest.get('migration')}, the target database at {target_rev}; "
                "run `ddfs migrate` on a database of the same version"
            )
        counts: dict[str, int] = {}
        with engine.begin() as conn:
            for table in _tables():
                if conn.execute(select(func.count()).select_from(table)).scalar():
                    raise RestoreError(f"the target database is not empty (table {table.name} has rows); restore into an empty one")
            for table in _tables():
                dt_cols = {c.name for c in table.columns if isinstance(c.type, DateTime)}
                name = f"tables/{table.name}.jsonl"
                if name not in zf.namelist():
                    counts[table.name] = 0
                    continue
                rows: list[dict[str, Any]] = []
                n = 0
                with zf.open(name) as f:
                    while line := f.readline(MAX_ROW_BYTES + 1):
                        if len(line) > MAX_ROW_BYTES:
                            raise RestoreError(f"a row of {name} is longer than {MAX_ROW_BYTES // 2**20} MiB: not a DDFS Lab export")
                        doc = json.loads(line)
                        if not isinstance(doc, dict):
                            raise RestoreError(f"a line of {name} is not a JSON object: not a DDFS Lab export")
                        for key, value in doc.items():
                            if isinstance(value, dict) and "$binary" in value and len(value) == 1:
                                doc[key] = zf.read(value["$binary"])
                            elif key in dt_cols and isinstance(value, str):
                                doc[key] = datetime.fromisoformat(value)
                        rows.append(doc)
                        n += 1
                        # Binary rows can be large: flush them one by one.
                        if len(rows) >= batch or any(isinstance(v, bytes) for v in doc.values()):
                            conn.execute(insert(table), rows)
                            rows = []
                if rows:
                    conn.execute(insert(table), rows)
                counts[table.name] = n
                progress(f"{table.name}: {n} rows")
            if engine.dialect.name == "postgresql":
                _reset_sequences(conn)
                _requeue_unfinished(conn)
    return counts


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
