"""Values that take seconds to compute and are the same every time for one version of the
code, computed once per installation and kept as files in the data folder.

The paper presets are fits (:mod:`ddfs.science.presets.paper_rig`, several starts of a bounded
least squares) and the paper's reproduction runs several more: 10-25 s on a 2-core machine,
which every process paid again at first use (each HTTP worker at its first ``/paper``, each
CLI run of ``ddfs paper``, the demo). :func:`stored` keeps such a value in memory for the
process and, given a folder (the server and the CLI pass ``Settings.computed_dir``, beside
numba's cache), in a file there for the next process. The science core only computes; this
layer owns the files.

A stored value is never stale: its file is named by a digest of every source file of
``ddfs.science``, of the module that defines the computation, and of the numpy and scipy
versions (:func:`source_digest`), so a change of the code computes it again.

Loading runs no code from the file. A file is a header line (JSON: format, name, digest, the
value's type and the SHA-256 of the payload) and the payload, JSON of plain data (numbers,
strings, lists, tuples, string-keyed dicts) and dataclasses of ``ddfs.science`` rebuilt
through their own constructors (:func:`encode`, :func:`decode`). A file that does not verify
(cut short, written by other code, edited) raises :class:`StoredValueError` inside, is logged
with its reason, and the value is computed again and the file replaced. Files are written to a
temporary name and renamed, so processes racing for the first computation each store a whole
file.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import inspect
import json
import logging
import os
import tempfile
import threading
from pathlib import Path
from typing import Any, Callable, Iterable, TypeVar

__all__ = ["FORMAT", "StoredValueError", "decode", "encode", "source_digest", "stored", "value_digest"]

T = TypeVar("T")

log = logging.getLogger(__name__)

#: Version of the file layout; a file of another layout is computed again.
FORMAT = 1
#: Dataclasses a stored value may hold come from this package (imported by name, never run).
_DATACLASS_PACKAGE = "ddfs.science."
_PACKAGE_ROOT = Path(__file__).resolve().parents[1]  # backend/ddfs

_MISSING = object()
_memo: dict[tuple[str, str, str], Any] = {}
_locks: dict[tuple[str, str], threading.Lock] = {}
_locks_guard = threading.Lock()


class StoredValueError(ValueError):
    """A stored file that does not verify: the reason names what is wrong."""


# -- the digest ----------------------------------------------------------------------------

def source_digest(root: Path, files: Iterable[Path], versions: str) -> str:
    """First 16 hex digits of SHA-256 over ``versions`` and, in path order, each file's path
    relative to ``root`` and its bytes."""
    digest = hashlib.sha256(versions.encode())
    for path in sorted(set(files)):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


_digests: dict[str, str] = {}


def value_digest(compute: Callable[[], Any]) -> str:
    """:func:`source_digest` of ``ddfs/science/**.py``, the file defining ``compute`` and the
    numpy and scipy versions (once per process and file)."""
    source = Path(inspect.getsourcefile(inspect.unwrap(compute)) or "").resolve()
    key = str(source)
    if key not in _digests:
        import numpy
        import scipy

        files = list((_PACKAGE_ROOT / "science").rglob("*.py"))
        if source.is_file() and source.is_relative_to(_PACKAGE_ROOT):
            files.append(source)
        _digests[key] = source_digest(_PACKAGE_ROOT, files, f"numpy {numpy.__version__} scipy {scipy.__version__}")
    return _digests[key]


# -- the payload ---------------------------------------------------------------------------

def encode(value: Any) -> Any:
    """``value`` as JSON-ready data that :func:`decode` turns back into an equal value of the
    same types. Containers are tagged (``{"list": [...]}``, ``{"tuple": [...]}``,
    ``{"dict": {...}}``, ``{"dataclass": ["module:Name", {field: value}]}``), scalars are
    themselves (floats exactly: JSON keeps their repr, NaN and infinities included).

    Raises
    ------
    TypeError
        For a value of another type (a numpy array, a set, a dataclass outside ``ddfs.science``
        or with a field its constructor does not take).
    """
    if value is None or isinstance(value, (bool, int, float, str)):
        if type(value) not in (type(None), bool, int, float, str):
            raise TypeError(f"cannot store a {type(value).__qualname__} (a subclass of a plain scalar)")
        return value
    if isinstance(value, list) and type(value) is list:
        return {"list": [encode(v) for v in value]}
    if isinstance(value, tuple) and type(value) is tuple:
        return {"tuple": [encode(v) for v in value]}
    if isinstance(value, dict) and type(value) is dict:
        if not all(type(k) is str for k in value):
            raise TypeError("cannot store a dict whose keys are not all str")
        return {"dict": {k: encode(v) for k, v in value.items()}}
    cls = type(value)
    if dataclasses.is_dataclass(value) and cls.__module__.startswith(_DATACLASS_PACKAGE) and "." not in cls.__qualname__:
        fields = dataclasses.fields(value)
        if not all(f.init for f in fields):
            raise TypeError(f"cannot store {cls.__qualname__}: a field its constructor does not take")
        return {"dataclass": [f"{cls.__module__}:{cls.__qualname__}", {f.name: encode(getattr(value, f.name)) for f in fields}]}
    raise TypeError(f"cannot store a {cls.__module__}.{cls.__qualname__}")


def _dataclass(name: Any) -> type:
    if not isinstance(name, str) or name.count(":") != 1:
        raise StoredValueError(f"a dataclass is named {name!r}, not 'module:Name'")
    module, qualname = name.split(":")
    if not module.startswith(_DATACLASS_PACKAGE) or not qualname.isidentifier():
        raise StoredValueError(f"dataclass {name!r} is not one of {_DATACLASS_PACKAGE.rstrip('.')}")
    try:
        cls = getattr(importlib.import_module(module), qualname)
    except (ImportError, AttributeError):
        raise StoredValueError(f"dataclass {name!r} does not exist") from None
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise StoredValueError(f"{name!r} is not a dataclass")
    return cls


def decode(data: Any) -> Any:
    """The value :func:`encode` made ``data`` from; dataclasses are rebuilt by their
    constructors (their own checks run).

    Raises
    ------
    StoredValueError
        Naming what in ``data`` is not an encoded value.
    """
    if data is None or isinstance(data, (bool, int, float, str)):
        return data
    if not (isinstance(data, dict) and len(data) == 1):
        raise StoredValueError(f"expected a tagged container, got {type(data).__name__} {str(data)[:80]!r}")
    (tag, body), = data.items()
    if tag in ("list", "tuple") and isinstance(body, list):
        items = [decode(v) for v in body]
        return items if tag == "list" else tuple(items)
    if tag == "dict" and isinstance(body, dict):
        return {k: decode(v) for k, v in body.items()}
    if tag == "dataclass" and isinstance(body, list) and len(body) == 2 and isinstance(body[1], dict):
        cls = _dataclass(body[0])
        names = {f.name for f in dataclasses.fields(cls) if f.init}
        if set(body[1]) - names:
            raise StoredValueError(f"{body[0]} has no field(s) {sorted(set(body[1]) - names)}")
        try:
            return cls(**{k: decode(v) for k, v in body[1].items()})
        except (TypeError, ValueError) as exc:  # its constructor refused the fields
            raise StoredValueError(f"{body[0]} refused the stored fields: {exc}") from None
    raise StoredValueError(f"unknown tag {tag!r} or a body of the wrong shape")


# -- the file ------------------------------------------------------------------------------

def _header(name: str, digest: str, expected: type, payload: bytes) -> dict[str, Any]:
    return {"format": FORMAT, "name": name, "digest": digest, "type": f"{expected.__module__}:{expected.__qualname__}",
            "sha256": hashlib.sha256(payload).hexdigest()}


def _read(path: Path, *, name: str, digest: str, expected: type[T]) -> T:
    """The value stored at ``path``, verified (module docstring); ``OSError`` if unreadable."""
    with open(path, "rb") as f:
        raw = f.read()
    head, sep, payload = raw.partition(b"\n")
    if not sep:
        raise StoredValueError("no header line")
    try:
        header = json.loads(head)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise StoredValueError(f"header is not JSON ({exc})") from None
    want = _header(name, digest, expected, payload)
    if not isinstance(header, dict) or header != want:
        diff = sorted(k for k in want if not isinstance(header, dict) or header.get(k) != want[k])
        raise StoredValueError(f"header does not match ({', '.join(diff) or 'extra keys'})")
    try:
        data = json.loads(payload)
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise StoredValueError(f"payload is not JSON ({type(exc).__name__})") from None
    try:
        value = decode(data)
    except RecursionError:
        raise StoredValueError("payload nested too deep") from None
    if type(value) is not expected:
        raise StoredValueError(f"holds a {type(value).__qualname__}, not a {expected.__qualname__}")
    if encode(value) != data:  # what the constructors made is what was stored, exactly
        raise StoredValueError("does not encode back to its payload")
    return value


def _write(path: Path, value: Any, *, name: str, digest: str, expected: type) -> None:
    payload = json.dumps(encode(value), separators=(",", ":"), allow_nan=True).encode()
    header = json.dumps(_header(name, digest, expected, payload), sort_keys=True).encode()
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(header + b"\n" + payload)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def _lock(folder: str, name: str) -> threading.Lock:
    with _locks_guard:
        return _locks.setdefault((folder, name), threading.Lock())


def stored(name: str, compute: Callable[[], T], *, expected: type[T], folder: str | os.PathLike | None) -> T:
    """``compute()``, once per process and, with a ``folder``, once per installation.

    Parameters
    ----------
    name : str
        The value's name; its file is ``<folder>/<name>-<digest>.json``.
    compute : callable
        Takes no arguments; its value depends on the code alone (module docstring).
    expected : type
        The type of its value; a stored file holding another is computed again.
    folder : path or None
        None: kept in memory only.

    Threads of one process compute a value once (one lock per value and folder: a value
    computed from another takes the other's lock inside its own); processes may race (module
    docstring). A folder that cannot be written leaves the value in memory, with a warning.
    """
    where = "" if folder is None else os.fspath(folder)
    digest = value_digest(compute)
    key = (where, name, digest)
    with _lock(where, name):
        if key in _memo:
            return _memo[key]
        path = Path(where) / f"{name}-{digest}.json" if where else None
        value: Any = _MISSING
        if path is not None:
            try:
                value = _read(path, name=name, digest=digest, expected=expected)
            except FileNotFoundError:
                pass
            except (OSError, StoredValueError) as exc:
                log.warning("computing %s again: %s cannot be used (%s)", name, path, exc)
        if value is _MISSING:
            value = compute()
            if path is not None:
                try:
                    _write(path, value, name=name, digest=digest, expected=expected)
                except (OSError, TypeError) as exc:
                    log.warning("%s is kept in memory only: it could not be stored in %s (%s)", name, path, exc)
        _memo[key] = value
        return value
