"""Spool files: where an upload is received and kept while it is parsed and stored.

Each is named ``upload-<pid>-<random>`` after the process that owns it. Every failure path
removes its file; a process that is killed cannot, so :func:`sweep` (run when a server starts)
removes the files whose owner is no longer alive. A file of a live process is never touched,
which makes the sweep safe beside another server or a ``ddfs import`` sharing the folder.
"""

from __future__ import annotations

import hashlib
import logging
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from ddfs.services.errors import TooLarge

log = logging.getLogger("ddfs.spool")

PREFIX = "upload-"
COPY_CHUNK = 1 << 20
_OWNED = re.compile(r"^upload-(\d+)-")


def prefix() -> str:
    """The ``tempfile`` prefix of this process's spool files."""
    return f"{PREFIX}{os.getpid()}-"


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def sweep(tmp_dir: Path) -> tuple[int, int]:
    """Remove the spool files in ``tmp_dir`` whose owning process is gone (and files of the
    old unowned ``upload-XXXX`` naming); returns (files, bytes) removed."""
    removed = freed = 0
    if not tmp_dir.is_dir():
        return 0, 0
    for path in tmp_dir.glob(f"{PREFIX}*"):
        owner = _OWNED.match(path.name)
        if owner is not None and _alive(int(owner.group(1))):
            continue
        try:
            size = path.stat().st_size
            path.unlink()
        except FileNotFoundError:
            continue
        removed, freed = removed + 1, freed + size
    if removed:
        log.warning("removed %d spool file(s) (%.1f MiB) left by processes that ended", removed, freed / 2**20)
    return removed, freed


@dataclass(frozen=True)
class Spooled:
    """An upload copied to a named file on disk (the importers want a path), with its digest."""

    path: Path
    sha256: str
    size: int


def spool(stream: BinaryIO, *, tmp_dir: Path, max_bytes: int) -> Spooled:
    """Copy ``stream`` to a named temporary file, hashing as it goes and stopping at ``max_bytes``."""
    tmp_dir.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=tmp_dir, prefix=prefix())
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
