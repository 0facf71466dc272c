"""The one way tests reach the real measurement files kept in ``tests/data/real/``.

The files travel with the repository (origin and licence in ``tests/data/real/README.md``), so a
fresh clone runs every test with nothing beside it. A missing file is an error naming the path,
never a skip: a test that silently stops reading real data proves nothing.
"""

from __future__ import annotations

from pathlib import Path

REAL_DATA = Path(__file__).resolve().parent / "data" / "real"


def real_file(relative: str) -> Path:
    """Path of one real file, e.g. ``real_file("uff/non_ascii_header.uff")``.

    Raises
    ------
    FileNotFoundError
        When the file is not in ``tests/data/real/``; the message says where it was looked for.
    """
    path = REAL_DATA / relative
    if not path.is_file():
        raise FileNotFoundError(f"real test file {relative!r} is not in {REAL_DATA} (see its README.md)")
    return path


def real_files(folder: str, pattern: str) -> list[Path]:
    """The real files of one folder matching a glob pattern, sorted; at least one, or an error."""
    found = sorted((REAL_DATA / folder).glob(pattern))
    if not found:
        raise FileNotFoundError(f"no real test file {pattern!r} in {REAL_DATA / folder} (see its README.md)")
    return found


PEER_DATA = Path(__file__).resolve().parent / "data" / "peer"


def peer_files(suite: str, pattern: str = "*") -> list[Path]:
    """The test files of a peer library kept in ``tests/data/peer/<suite>/`` (``pyuff``,
    ``nptdms``, ``lvm``; origin and licence in ``tests/data/peer/README.md``), licences and
    notes left out; at least one, or an error."""
    found = sorted(p for p in (PEER_DATA / suite).glob(pattern)
                   if p.is_file() and not p.name.startswith(("LICENSE", "COPYING")) and p.suffix != ".md")
    if not found:
        raise FileNotFoundError(f"no peer test file {pattern!r} in {PEER_DATA / suite} (see tests/data/peer/README.md)")
    return found
