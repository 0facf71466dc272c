"""The file formats ingest reads, one declaration each.

A :class:`FileFormat` says what it is called in every list of accepted formats (the API's
upload description, the upload page and the empty-state hint are generated from
:data:`FORMATS`), which extensions it answers to, how its content is recognised whatever the
extension, and which reader turns it into a raw table. Detection (:func:`detect_format`)
tries the binary formats in order, refuses files that are something else (a ZIP, a PDF,
plain HDF5) with what to do instead, then the text formats.

Readers are named ``"module:function"`` within ``ddfs.ingest`` and imported on first use: the
TDMS, UFF and HDF5 libraries cost seconds of start-up for a CSV-only session otherwise.
"""

from __future__ import annotations

import importlib
import pathlib
import re
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from .errors import IngestError, unsupported

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
TDMS_LEAD_IN = b"TDSm"
_COMPLEX_LINE = re.compile(rb"^\s*\(?\s*[+-]?(\d|\.|nan|inf)[^,;\t]*j\s*\)?\s*$", re.IGNORECASE)
_UFF_START = re.compile(rb"^\s*-1\s*\r?\n\s*\d+")


def _first_line(head: bytes) -> bytes:
    if head.startswith(b"\xef\xbb\xbf"):  # a UTF-8 BOM is not part of the first line
        head = head[3:]
    for line in head.splitlines():
        if line.strip():
            return line
    return b""


def _is_mat(ext: str, head: bytes) -> bool:
    return ext == ".mat" or head.startswith(b"MATLAB")


def _is_hdf5_mat(head: bytes) -> bool:
    # v7.3 files are HDF5 with a 512-byte MATLAB header before the signature
    return head.startswith(HDF5_SIGNATURE) or head[512:520] == HDF5_SIGNATURE or head.startswith(b"MATLAB 7.3")


@dataclass(frozen=True)
class FileFormat:
    """One readable format.

    Attributes
    ----------
    name : str
        Stored on the dataset (``format``).
    title : str
        How lists of accepted formats name it (formats sharing a title are listed once).
    extensions : tuple of str
        Lower-case, with the dot (``""`` for none).
    matches : callable
        ``(extension, first 1024 bytes) -> bool``: this format claims the file.
    reader : str
        ``"module:function"`` in ``ddfs.ingest``; called as ``function(path, kind=, meta=)``
        (plus ``filename=`` when ``wants_filename``, ``settings=`` when the format has
        ``settings``) and returning a raw table (:class:`~ddfs.ingest.table.RawTable`).
    binary : bool
        Tried before the refusals and the text formats.
    settings : tuple of str
        The import settings the reader itself resolves (:mod:`ddfs.ingest.settings`; the
        layout settings apply to every format).
    kind : str or None
        The one dataset kind the format can hold, if it holds only one (the proposal's kind).
    """

    name: str
    title: str
    extensions: tuple[str, ...]
    matches: Callable[[str, bytes], bool]
    reader: str
    binary: bool = True
    wants_filename: bool = False
    # The reader takes ``limits=`` (ddfs.ingest.limits.IngestLimits) and enforces them while reading.
    wants_limits: bool = True
    # The reader takes ``received=`` (ddfs.ingest.received.ReceivedFile) and reads the file
    # while it arrives; the others are called once the whole file is there.
    streams: bool = False
    settings: tuple[str, ...] = ()
    kind: str | None = None

    def read(self, path: pathlib.Path, *, kind: Any, meta: Mapping[str, Any], settings: Any, filename: str, limits: Any,
             received: Any = None) -> Any:
        """The raw table."""
        module, function = self.reader.split(":")
        read = getattr(importlib.import_module(f"{__package__}.{module}"), function)
        extra = {**({"filename": filename} if self.wants_filename else {}), **({"limits": limits} if self.wants_limits else {}),
                 **({"received": received} if received is not None else {}), **({"settings": settings} if self.settings else {})}
        return read(path, kind=kind, meta=meta, **extra)


TEXT_EXTENSIONS = (".csv", ".tsv", ".txt", ".dat", ".asc", "")

#: In the order detection tries them.
FORMATS: tuple[FileFormat, ...] = (
    FileFormat("tdms", "TDMS", (".tdms",), lambda ext, head: ext == ".tdms" or head.startswith(TDMS_LEAD_IN),
               "tdms_format:read_tdms", settings=("group",)),
    FileFormat("mat73", "MATLAB .mat (v5, v7.3)", (".mat",), lambda ext, head: _is_mat(ext, head) and _is_hdf5_mat(head),
               "mat_format:read_mat73"),
    FileFormat("mat5", "MATLAB .mat (v5, v7.3)", (".mat",), _is_mat, "mat_format:read_mat5"),
    FileFormat("uff", "UFF 58/58b (.uff, .unv)", (".uff", ".unv", ".uf"),
               lambda ext, head: ext in (".uff", ".unv", ".uf") or bool(_UFF_START.match(head)), "uff_format:read_uff",
               wants_limits=False),
    FileFormat("lvm", "NI LabVIEW Measurement (.lvm)", (".lvm",),
               lambda ext, head: ext == ".lvm" or _first_line(head).startswith(b"LabVIEW Measurement"), "lvm_format:read_lvm",
               binary=False, settings=("encoding",)),
    FileFormat("frf_text", "text FRF (.txt, complex numbers)", (".txt",),
               lambda ext, head: ext == ".txt" and bool(_COMPLEX_LINE.match(_first_line(head))), "text_frf:read_frf_text",
               binary=False, wants_filename=True, wants_limits=False, settings=("frequency_start", "frequency_step"),
               kind="frf"),
    FileFormat("csv", "CSV/TSV/TXT (delimited text)", TEXT_EXTENSIONS, lambda ext, head: ext in TEXT_EXTENSIONS,
               "csv_format:read_csv", binary=False, streams=True,
               settings=("encoding", "delimiter", "decimal", "skip_lines", "comment_prefix", "header", "units_row")),
)
BY_NAME: dict[str, FileFormat] = {f.name: f for f in FORMATS}

#: Every accepted format once, for messages, the API description and the pages.
ACCEPTED = ", ".join(dict.fromkeys(f.title for f in FORMATS))

# Files people upload by mistake, recognised by their first bytes, with what to do instead.
_KNOWN_OTHERS = {
    b"PK\x03\x04": "a ZIP container (e.g. .xlsx); export the sheet as CSV",
    b"%PDF": "a PDF document",
    b"\x89PNG": "a PNG image",
    b"\xd0\xcf\x11\xe0": "an OLE2 file (e.g. old .xls); export the sheet as CSV",
}


def _refusal(ext: str, head: bytes, filename: str) -> str | None:
    """Why a file no binary format claimed is refused before the text formats are tried."""
    if ext == ".tdms_index":
        return "a .tdms_index file only indexes a .tdms file; upload the .tdms file itself"
    if ext in (".h5", ".hdf5") or head.startswith(HDF5_SIGNATURE):
        return f"{filename!r} is plain HDF5; save it as a MATLAB v7.3 .mat or export CSV. Accepted: {ACCEPTED}"
    return None


def detect_format(path: pathlib.Path, filename: str) -> FileFormat:
    """The format of the file at ``path`` named ``filename``.

    Raises
    ------
    IngestError
        415 when the extension or content is of a format not accepted; 422 for an empty file.
    """
    with path.open("rb") as fh:
        return detect_format_of(fh.read(HEAD_BYTES), filename)


#: What detection looks at: the first bytes of the file.
HEAD_BYTES = 1024


def check_not_empty(size: int, filename: str) -> None:
    """A 422 for a file of ``size`` 0 (an upload checks this before it starts a parse)."""
    if size == 0:
        raise IngestError("Empty file", f"{filename!r} is empty (0 bytes)")


def detect_format_of(head: bytes, filename: str) -> FileFormat:
    """:func:`detect_format` from the file's first :data:`HEAD_BYTES` bytes."""
    ext = pathlib.PurePath(filename).suffix.lower()
    check_not_empty(len(head), filename)
    for magic, what in _KNOWN_OTHERS.items():
        if head.startswith(magic):
            raise unsupported(f"{filename!r} is {what}; accepted formats: {ACCEPTED}")
    for fmt in (f for f in FORMATS if f.binary):
        if fmt.matches(ext, head):
            return fmt
    refusal = _refusal(ext, head, filename)
    if refusal:
        raise unsupported(refusal)
    for fmt in (f for f in FORMATS if not f.binary):
        if fmt.matches(ext, head):
            return fmt
    raise unsupported(f"extension {ext!r} of {filename!r} is not an accepted format; accepted: {ACCEPTED}")
