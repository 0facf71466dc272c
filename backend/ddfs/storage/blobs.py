"""Content-addressed blob store on top of the ``blobs`` table."""

from __future__ import annotations

import hashlib

from sqlalchemy import delete, exists, select, union_all
from sqlalchemy.orm import Session

from ddfs.storage.models import Blob, Dataset, DatasetChannel


def sha256_of(data: bytes | memoryview) -> str:
    return hashlib.sha256(data).hexdigest()


def put(session: Session, data: bytes, *, codec: str, sha256: str | None = None) -> str:
    """Store ``data`` unless identical bytes are already there; return its sha256."""
    digest = sha256 or sha256_of(data)
    if session.get(Blob, digest) is None:
        session.add(Blob(sha256=digest, size=len(data), codec=codec, data=data))
    return digest


def get(session: Session, sha256: str) -> Blob | None:
    return session.get(Blob, sha256)


def delete_unreferenced(session: Session, candidates: set[str]) -> int:
    """Delete those of ``candidates`` that no dataset or channel references any more."""
    if not candidates:
        return 0
    session.flush()
    referenced = union_all(
        select(Dataset.sha256.label("sha")).where(Dataset.sha256.in_(candidates)),
        select(DatasetChannel.blob_sha256.label("sha")).where(DatasetChannel.blob_sha256.in_(candidates)),
    ).subquery()
    still_used = set(session.scalars(select(referenced.c.sha)))
    orphans = candidates - still_used
    if orphans:
        session.execute(delete(Blob).where(Blob.sha256.in_(orphans)))
    return len(orphans)


def blob_exists(session: Session, sha256: str) -> bool:
    return bool(session.scalar(select(exists().where(Blob.sha256 == sha256))))
