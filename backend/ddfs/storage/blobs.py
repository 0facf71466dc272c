"""Content-addressed blob store: ``blobs`` rows with their bytes in ``blob_chunks``."""

from __future__ import annotations

import hashlib
from typing import BinaryIO, Iterable, Iterator

from sqlalchemy import delete, exists, func, insert, select, union_all, update
from sqlalchemy.orm import Session

from ddfs.storage.database import BINARY_RESULTS
from ddfs.storage.models import Blob, BlobChunk, Dataset, DatasetChannel

#: Bytes per chunk row. 1 MiB rather than 4: a chunk stays below the server's mmap threshold
#: (ddfs.allocator), so its buffers (the read from the spool file, SQLite's record) reuse the
#: heap instead of faulting in fresh pages; storing a 104 MB original took 0.28 CPU s in 1 MiB
#: chunks against 0.47-0.51 in 4 MiB ones.
CHUNK_BYTES = 1024 * 1024

#: Options of every statement that reads chunk bytes (:data:`ddfs.storage.database.BINARY_RESULTS`).
_BYTES = {BINARY_RESULTS: True}


def sha256_of(data: bytes | memoryview) -> str:
    return hashlib.sha256(data).hexdigest()


def _claim_row(session: Session, digest: str, size: int, codec: str) -> bool:
    """Insert the blob row unless it exists; True when this transaction inserted it.

    ``ON CONFLICT DO NOTHING`` rather than check-then-insert: two uploads sharing bytes (two
    sweeps with the same time vector) may store them at the same moment."""
    values = {"sha256": digest, "size": size, "codec": codec, "n_chunks": 0}
    dialect = session.get_bind().dialect.name
    if dialect == "postgresql":
        from sqlalchemy.dialects.postgresql import insert as pg_insert

        stmt = pg_insert(Blob).values(**values).on_conflict_do_nothing(index_elements=["sha256"])
    else:
        from sqlalchemy.dialects.sqlite import insert as sqlite_insert

        stmt = sqlite_insert(Blob).values(**values).on_conflict_do_nothing(index_elements=["sha256"])
    # RETURNING, not rowcount: an ORM-enabled insert reports no row count on psycopg.
    return session.execute(stmt.returning(Blob.sha256)).scalar_one_or_none() is not None


def _insert(session: Session, digest: str, size: int, codec: str, chunks: Iterator[bytes]) -> None:
    session.flush()
    if not _claim_row(session, digest, size, codec):
        return
    n = 0
    for n, chunk in enumerate(chunks, start=1):
        # Core inserts, one chunk at a time: the ORM would keep every chunk in its identity map.
        session.execute(insert(BlobChunk), [{"sha256": digest, "seq": n - 1, "data": chunk}])
    session.execute(update(Blob).where(Blob.sha256 == digest).values(n_chunks=n))


def put(session: Session, data: bytes, *, codec: str, sha256: str | None = None) -> str:
    """Store ``data`` unless identical bytes are already there; return its sha256."""
    digest = sha256 or sha256_of(data)
    if not blob_exists(session, digest):
        view = memoryview(data)
        _insert(session, digest, len(data), codec, (bytes(view[i:i + CHUNK_BYTES]) for i in range(0, len(data), CHUNK_BYTES)))
    return digest


def put_file(session: Session, stream: BinaryIO, *, sha256: str, size: int, codec: str) -> str:
    """Store the bytes of an open file whose digest is already known, chunk by chunk."""
    return put_chunks(session, iter(lambda: stream.read(CHUNK_BYTES), b""), sha256=sha256, size=size, codec=codec)


def put_chunks(session: Session, chunks: Iterable[bytes], *, sha256: str, size: int, codec: str) -> str:
    """Store bytes given as chunks of at most :data:`CHUNK_BYTES`, whose digest is already known."""
    if not blob_exists(session, sha256):
        _insert(session, sha256, size, codec, iter(chunks))
    return sha256


def get(session: Session, sha256: str) -> Blob | None:
    return session.get(Blob, sha256)


def iter_bytes(session: Session, sha256: str) -> Iterator[bytes]:
    """The blob's chunks in order, one query each, so a large file streams out."""
    n = session.scalar(select(Blob.n_chunks).where(Blob.sha256 == sha256)) or 0
    for seq in range(n):
        yield session.scalar(select(BlobChunk.data).where(BlobChunk.sha256 == sha256, BlobChunk.seq == seq).execution_options(**_BYTES))


def codecs(session: Session, shas: set[str]) -> dict[str, str]:
    """``{sha: codec}`` of the blobs."""
    return {sha: codec for sha, codec in session.execute(select(Blob.sha256, Blob.codec).where(Blob.sha256.in_(shas)))}


def read(session: Session, sha256: str) -> bytes:
    return b"".join(iter_bytes(session, sha256))


def read_many(session: Session, shas: set[str]) -> dict[str, tuple[str, bytes]]:
    """``{sha: (codec, bytes)}`` for small blobs (channel arrays), in one query (each query is a
    round trip to PostgreSQL, which costs more than the read of a small blob)."""
    parts: dict[str, tuple[str, list[bytes]]] = {}
    # an outer join: a blob of no bytes has no chunk row
    rows = session.execute(select(Blob.sha256, Blob.codec, BlobChunk.data).outerjoin(BlobChunk, BlobChunk.sha256 == Blob.sha256)
                           .where(Blob.sha256.in_(shas)).order_by(Blob.sha256, BlobChunk.seq).execution_options(**_BYTES))
    for sha, codec, data in rows:
        chunks = parts.setdefault(sha, (codec, []))[1]
        if data is not None:
            chunks.append(data)
    return {s: (codec, b"".join(chunks)) for s, (codec, chunks) in parts.items()}


def read_heads(session: Session, shas: set[str]) -> dict[str, tuple[str, int, bytes]]:
    """``{sha: (codec, n_chunks, first chunk's bytes)}`` of the blobs, in one query: the first
    chunk is the whole of a blob of one chunk, and holds an array blob's frame index."""
    rows = session.execute(select(Blob.sha256, Blob.codec, Blob.n_chunks, BlobChunk.data)
                           .outerjoin(BlobChunk, (BlobChunk.sha256 == Blob.sha256) & (BlobChunk.seq == 0)).where(Blob.sha256.in_(shas))
                           .execution_options(**_BYTES))
    return {sha: (codec, n, data or b"") for sha, codec, n, data in rows}


def read_range(session: Session, sha256: str, start: int, stop: int) -> bytes:
    """Bytes ``[start, stop)`` of a blob, fetching only the chunk rows that hold them."""
    sizes = session.execute(select(BlobChunk.seq, func.length(BlobChunk.data)).where(BlobChunk.sha256 == sha256).order_by(BlobChunk.seq)).all()
    offsets = [0]
    for _, size in sizes:
        offsets.append(offsets[-1] + size)
    seqs = [seq for (seq, _), lo, hi in zip(sizes, offsets[:-1], offsets[1:]) if lo < stop and hi > start]
    if not seqs:
        return b""
    data = b"".join(session.scalars(select(BlobChunk.data).where(BlobChunk.sha256 == sha256, BlobChunk.seq.in_(seqs))
                                    .order_by(BlobChunk.seq).execution_options(**_BYTES)))
    base = offsets[seqs[0]]
    return data[start - base: stop - base]


def delete_unreferenced(session: Session, candidates: set[str]) -> int:
    """Delete those of ``candidates`` that no dataset, channel or channel overview references any more."""
    if not candidates:
        return 0
    session.flush()
    referenced = union_all(
        select(Dataset.sha256.label("sha")).where(Dataset.sha256.in_(candidates)),
        select(DatasetChannel.blob_sha256.label("sha")).where(DatasetChannel.blob_sha256.in_(candidates)),
        select(DatasetChannel.overview_sha256.label("sha")).where(DatasetChannel.overview_sha256.in_(candidates)),
    ).subquery()
    still_used = set(session.scalars(select(referenced.c.sha)))
    orphans = candidates - still_used
    if orphans:
        session.execute(delete(BlobChunk).where(BlobChunk.sha256.in_(orphans)))
        session.execute(delete(Blob).where(Blob.sha256.in_(orphans)))
    return len(orphans)


def blob_exists(session: Session, sha256: str) -> bool:
    return bool(session.scalar(select(exists().where(Blob.sha256 == sha256))))
