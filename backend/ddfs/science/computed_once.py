"""Results that take seconds to compute and are the same every time for one version of the
science code, computed once per installation and kept in a folder.

The paper presets are fits (:mod:`.presets.paper_rig`, several starts of a bounded least
squares) and the paper's reproduction runs several more: 10-25 s on this 2-core machine, which
every process paid again at first use (each HTTP worker at its first ``/paper``, each job or CLI
process that names the paper rig). :func:`computed_once` keeps the value in memory for the
process and, once :func:`configure` has named a folder (the server, its job processes and the
CLI put it in the data folder, beside numba's cache), in a file there for the next process.

A stored value is never stale: its file is named by a digest of every source file of
``ddfs.science`` and the numpy and scipy versions, so that a change of the code that computes it
computes it again. A file that cannot be read (cut short, written by another Python) is computed
again and replaced; files are written to a temporary name and renamed, so that processes racing
for the first computation each store a whole file. The folder is as trusted as the numba cache
beside it, which holds machine code the processes run: both are the installation's own.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import tempfile
import threading
from pathlib import Path
from typing import Callable, TypeVar

__all__ = ["computed_once", "configure", "source_digest"]

T = TypeVar("T")

_folder: Path | None = None


def configure(path: str | os.PathLike | None) -> None:
    """Where stored values are kept (None: in memory only, the default)."""
    global _folder
    _folder = None if path is None else Path(path)


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """Digest of every ``.py`` file under ``ddfs/science`` and the numpy and scipy versions."""
    import numpy
    import scipy  # here: configure() is called by every CLI command, which need not load them

    digest = hashlib.sha256(f"numpy {numpy.__version__} scipy {scipy.__version__}".encode())
    root = Path(__file__).resolve().parent
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def computed_once(name: str) -> Callable[[Callable[[], T]], Callable[[], T]]:
    """Decorate a function of no arguments whose value depends on the science code alone."""

    def wrap(fn: Callable[[], T]) -> Callable[[], T]:
        # one lock per value: a value computed from another (the reproduction from the presets)
        # takes the other's lock inside its own
        lock = threading.Lock()

        @functools.lru_cache(maxsize=1)
        @functools.wraps(fn)
        def value() -> T:
            where = _folder
            if where is None:
                return fn()
            path = where / f"{name}-{source_digest()}.pickle"
            with lock:  # threads of one process compute it once; processes may race (see module)
                try:
                    with open(path, "rb") as f:
                        return pickle.load(f)
                except Exception:  # noqa: BLE001 - missing or unreadable: computed again
                    pass
                result = fn()
                _store(path, result)
                return result

        return value

    return wrap


def _store(path: Path, value) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError:
        # a read-only or full data folder: the value stays in memory for this process
        pass
