"""Which reader a file goes to: extension first, confirmed (or overruled) by magic bytes."""

from __future__ import annotations

import pathlib
import re

from .errors import IngestError, unsupported

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
TDMS_LEAD_IN = b"TDSm"
_COMPLEX_LINE = re.compile(rb"^\s*\(?\s*[+-]?(\d|\.|nan|inf)[^,;\t]*j\s*\)?\s*$", re.IGNORECASE)
_UFF_START = re.compile(rb"^\s*-1\s*\r?\n\s*\d+")

TEXT_EXTENSIONS = {".csv", ".tsv", ".txt", ".dat", ".asc", ""}
ACCEPTED = "CSV/TSV/TXT (delimited text), TDMS, UFF 58/58b (.uff, .unv), MATLAB .mat (v5, v7.3), text FRF (.txt)"

# Formats people upload by mistake, with what to do instead.
_KNOWN_OTHERS = {
    b"PK\x03\x04": "a ZIP container (e.g. .xlsx); export the sheet as CSV",
    b"%PDF": "a PDF document",
    b"\x89PNG": "a PNG image",
    b"\xd0\xcf\x11\xe0": "an OLE2 file (e.g. old .xls); export the sheet as CSV",
}


def _first_line(head: bytes) -> bytes:
    if head.startswith(b"\xef\xbb\xbf"):  # a UTF-8 BOM is not part of the first line
        head = head[3:]
    for line in head.splitlines():
        if line.strip():
            return line
    return b""


def detect_format(path: pathlib.Path, filename: str) -> str:
    """``"csv"``, ``"frf_text"``, ``"tdms"``, ``"uff"``, ``"mat5"`` or ``"mat73"``.

    Raises
    ------
    IngestError
        415 when the extension or content is of a format not accepted; 422 for an empty file.
    """
    ext = pathlib.PurePath(filename).suffix.lower()
    with path.open("rb") as fh:
        head = fh.read(1024)
    if not head:
        raise IngestError("Empty file", f"{filename!r} is empty (0 bytes)")
    for magic, what in _KNOWN_OTHERS.items():
        if head.startswith(magic):
            raise unsupported(f"{filename!r} is {what}; accepted formats: {ACCEPTED}")
    if ext == ".tdms" or head.startswith(TDMS_LEAD_IN):
        return "tdms"
    if ext == ".tdms_index":
        raise unsupported("a .tdms_index file only indexes a .tdms file; upload the .tdms file itself")
    if ext == ".mat" or head.startswith(b"MATLAB"):
        if head.startswith(HDF5_SIGNATURE) or head[512:520] == HDF5_SIGNATURE or head.startswith(b"MATLAB 7.3"):
            return "mat73"
        return "mat5"
    if ext in (".uff", ".unv", ".uf") or _UFF_START.match(head):
        return "uff"
    if ext in (".h5", ".hdf5") or head.startswith(HDF5_SIGNATURE):
        raise unsupported(f"{filename!r} is plain HDF5; save it as a MATLAB v7.3 .mat or export CSV. Accepted: {ACCEPTED}")
    if ext in TEXT_EXTENSIONS:
        if ext == ".txt" and _COMPLEX_LINE.match(_first_line(head)):
            return "frf_text"
        return "csv"
    raise unsupported(f"extension {ext!r} of {filename!r} is not an accepted format; accepted: {ACCEPTED}")
