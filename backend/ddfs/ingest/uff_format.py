"""Universal File Format dataset 58 / 58b (pyuff) -> RawTable.

Time records (function type 1) give one channel per record, named from the response DOF
(``rsp_ent_name`` such as ``"1+Z"``, else node and direction, else the id line), and the clock
of their abscissa (the layout step builds ``time`` from it); a time record of complex values
gives ``<name>_re`` / ``<name>_im``, with a warning. FRFs (function type 4) give ``frequency`` +
``<name>_re`` / ``<name>_im``. Other function types (PSD, coherence, ...) are refused with the
type named: no dataset kind holds them, and an auto-spectrum is not an FRF. Records of other
dataset types beside the 58s (nodes, trace lines, units, modal results) are named in the
warnings, since they are not imported.

Binary 58b files whose records end in a misplaced ``-1`` line (as many commercial exports
do) are first read as they are; if pyuff fails, a temporary copy repaired by
``pyuff.fix_58b`` is read and a warning says so.
"""

from __future__ import annotations

import contextlib
import io
import pathlib
import re
import shutil
import tempfile
import warnings as _warnings
from typing import Any, Mapping

import numpy as np

from .errors import IngestError
from .kinds import KindSpec
from .table import RawTable, jsonable

# UFF 58 record 6, field 1 (function type), from the UFF dataset 58 specification.
FUNCTION_TYPES = {
    0: "general or unknown", 1: "time response", 2: "auto spectrum", 3: "cross spectrum",
    4: "frequency response function", 5: "transmissibility", 6: "coherence", 7: "auto correlation",
    8: "cross correlation", 9: "power spectral density", 10: "energy spectral density",
    11: "probability density function", 12: "spectrum", 13: "cumulative frequency distribution",
    14: "peaks valley", 15: "stress/cycles", 16: "strain/cycles", 17: "orbit", 18: "mode indicator function",
    19: "force pattern", 20: "partial power", 21: "partial coherence", 22: "eigenvalue", 23: "eigenvector",
    24: "shock response spectrum", 25: "finite impulse response filter", 26: "multiple coherence",
    27: "order function", 28: "phase compensation",
}
_DIRECTIONS = {0: "", 1: "+X", 2: "+Y", 3: "+Z", 4: "+RX", 5: "+RY", 6: "+RZ",
               -1: "-X", -2: "-Y", -3: "-Z", -4: "-RX", -5: "-RY", -6: "-RZ"}
_TIME_ABSCISSA = 17  # abscissa specific data type "time"


_RECORD_58 = re.compile(rb"(?m)^[ \t]*-1[ \t]*\r?\n[ \t]*58b?\b")
_RECORD_58_TEXT = re.compile(r"(?m)^[ \t]*-1[ \t]*\r?\n[ \t]*58b?\b")


def _quiet(fn, *args):
    """Call a pyuff function with its prints and warnings captured."""
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink), _warnings.catch_warnings():
        _warnings.simplefilter("ignore")
        return fn(*args)


#: What the dataset types a measurement file carries beside its 58s hold.
DATASET_TYPES = {15: "nodes", 18: "coordinate systems", 55: "data at nodes (e.g. mode shapes)", 58: "function at nodal DOF",
                 82: "trace lines", 151: "header", 164: "units", 2411: "nodes", 2412: "elements", 2414: "analysis data at nodes",
                 1858: "qualifiers of dataset 58", 2420: "coordinate systems"}


def _read_sets(path: pathlib.Path) -> tuple[list[int], list[dict]]:
    import pyuff

    uff = _quiet(pyuff.UFF, str(path))
    types = [int(t) for t in np.atleast_1d(uff.get_set_types())]
    wanted = [i for i, t in enumerate(types) if t == 58]
    if not wanted:
        return types, []
    sets = _quiet(uff.read_sets, wanted)
    if isinstance(sets, dict):
        sets = [sets]
    # pyuff passes over a last record cut short; count the dataset-58 headers in the bytes.
    started = len(_RECORD_58.findall(path.read_bytes()))
    if started > len(wanted):
        raise IngestError("Corrupt UFF", f"the file starts {started} function records (dataset 58) but only {len(wanted)} are "
                          "complete: it is truncated")
    return types, list(sets)


#: Lines of a dataset 58 record's header: the ``-1`` and ``58`` lines, then records 1 to 11.
_HEADER_LINES = 13


def _latin1_headers(path: pathlib.Path, sets: list[dict]) -> list[dict]:
    """Header texts pyuff could not decode, read again as Latin-1 (ISO 8859-1).

    pyuff decodes headers as UTF-8 with ``errors="replace"``, so the Latin-1 bytes many
    commercial exports write (``m/s\xb2`` for m/s², ``\xb0C``) arrive as U+FFFD. Each such field
    is looked up in its own record's header lines read as Latin-1 (the k-th dataset 58 of the
    file for the k-th record), with one character where pyuff put each U+FFFD: two records
    ``Lager Ä`` and ``Lager Ö`` keep their own letters. A field not found that way keeps
    pyuff's text.
    """
    if not any(isinstance(v, str) and "\ufffd" in v for d in sets for v in d.values()):
        return sets
    text = path.read_bytes().decode("latin-1")  # every byte is one character: no error possible
    starts = [m.start() for m in _RECORD_58_TEXT.finditer(text)]
    fixed = []
    for k, d in enumerate(sets):
        d = dict(d)
        header = ""
        if k < len(starts):
            header = "".join(text[starts[k]: starts[k] + 100 * _HEADER_LINES].splitlines(keepends=True)[:_HEADER_LINES])
        for key, value in d.items():
            if isinstance(value, str) and "\ufffd" in value:
                pattern = "".join("[\x80-\xff]" if c == "\ufffd" else re.escape(c) for c in value)
                match = re.search(pattern, header)
                if match is not None:
                    d[key] = match.group(0)
        fixed.append(d)
    return fixed


def _is_binary_58b(path: pathlib.Path) -> bool:
    with path.open("rb") as fh:
        return re.search(rb"^\s*58b\b", fh.read(4096), re.MULTILINE) is not None


def _label(node: int, direction: int, ent: str) -> str | None:
    ent = (ent or "").strip()
    if ent and ent.upper() != "NONE":
        return ent
    if node:
        return f"{node}{_DIRECTIONS.get(direction, f'dir{direction}')}"
    return None


def _unit(text: str) -> str:
    text = (text or "").strip()
    return "" if text.upper() == "NONE" else text.replace(",", "_")


def read_uff(path: pathlib.Path, *, kind: KindSpec, meta: Mapping[str, Any]) -> RawTable:
    """Read the dataset-58 records of a UFF file, with the clock of a time record's abscissa."""
    warnings: list[str] = []
    binary = _is_binary_58b(path)
    sets = _function_records(path, binary=binary, warnings=warnings)
    ftype, is_time = _function_type(sets, kind)
    fname = FUNCTION_TYPES.get(ftype, "unknown")
    columns, units, records, abscissa = _record_channels(sets, is_time=is_time, warnings=warnings)
    first = sets[0]
    step = start = None
    if is_time:
        inc = float(first.get("abscissa_inc", 0.0))
        if int(first.get("abscissa_spacing", 0)) == 1 and inc > 0:
            # The layout step builds the time as min + k*inc: pyuff's x is that already, but
            # ASCII and binary files then give bit-identical time channels.
            step, start = inc, float(first.get("abscissa_min", 0.0))
        else:
            columns = {"time": abscissa, **columns}
            units = {"time": "s", **units}
    else:
        columns = {"frequency": abscissa, **columns}
        units = {"frequency": "Hz", **units}
    file_meta = {
        "uff": {"binary": binary, "function_type": ftype, "function": fname, "records": jsonable(records)},
        "dofs": [r["channel"] for r in records],
    }
    fmt = "uff58b" if binary else "uff58"
    return RawTable(fmt, columns, units, file_meta, warnings, time_step=step, time_start=start)


def _function_records(path: pathlib.Path, *, binary: bool, warnings: list[str]) -> list[dict[str, Any]]:
    """The file's dataset 58 records as pyuff reads them (headers pyuff could not decode read
    again as Latin-1); a binary 58b file pyuff cannot read is read from a copy repaired with
    ``pyuff.fix_58b``, and records of other dataset types are named, in ``warnings``."""
    try:
        types, sets = _read_sets(path)
    except Exception as exc:  # pyuff raises anything from ValueError to IndexError on bad bytes
        if not binary:
            raise IngestError("Corrupt UFF", f"pyuff could not read the file: {type(exc).__name__}: {exc}") from None
        import pyuff

        with tempfile.TemporaryDirectory() as tmp:
            copy = pathlib.Path(tmp) / "upload.uff"
            shutil.copyfile(path, copy)
            fixed = pathlib.Path(tmp) / "fixed.uff"
            try:
                _quiet(pyuff.fix_58b, str(copy), str(fixed))
                types, sets = _read_sets(fixed)
            except Exception as exc2:
                raise IngestError(
                    "Corrupt UFF",
                    f"pyuff could not read the binary UFF 58b file ({type(exc).__name__}: {exc}), "
                    f"nor a copy repaired with pyuff.fix_58b ({type(exc2).__name__}: {exc2})",
                ) from None
        warnings.append("the UFF 58b file has a malformed record end; it was read from a copy repaired with pyuff.fix_58b")
    sets = _latin1_headers(path, sets)
    if not sets:
        present = ", ".join(f"{t} ({DATASET_TYPES.get(t, 'not read here')})" for t in dict.fromkeys(types)) or "none"
        raise IngestError(
            "No function data",
            f"the UFF file holds no dataset 58 (function at nodal DOF) records, so there is no measured data; "
            f"dataset types present: {present}",
        )
    others = sorted({t for t in types if t != 58})
    if others:
        warnings.append("the UFF file also holds records of dataset type(s) "
                        + ", ".join(f"{t} ({DATASET_TYPES.get(t, 'not read here')})" for t in others)
                        + "; only its dataset 58 records (functions) are imported")
    return sets


def _function_type(sets: list[dict[str, Any]], kind: KindSpec) -> tuple[int, bool]:
    """The records' one function type, and whether they are time responses; refused unless
    ``kind`` takes them (an FRF kind takes type 4, a time kind time responses)."""
    func_types = sorted({int(s.get("func_type", -1)) for s in sets})
    if len(func_types) > 1:
        raise IngestError("Mixed UFF records", "records of several function types in one file: "
                          + ", ".join(f"{t} ({FUNCTION_TYPES.get(t, 'unknown')})" for t in func_types))
    ftype = func_types[0]
    is_time = ftype == 1 or (ftype == 0 and int(sets[0].get("abscissa_spec_data_type", 0)) == _TIME_ABSCISSA)
    # kind None: the records as the file holds them (the import step's columns before a kind is chosen)
    wants_time = is_time if kind is None else any("time" in layout for layout in kind.layouts)
    fname = FUNCTION_TYPES.get(ftype, "unknown")
    if kind is not None and is_time and not wants_time:
        raise IngestError("Wrong function type", f"the UFF records are time responses (function type {ftype}); kind {kind.name!r} needs "
                          + ("function type 4 (frequency response function)" if kind.name == "frf" else "a table, not a time record"))
    elif kind is not None and not is_time and not (ftype == 4 and kind.name == "frf"):
        need = "function type 4 (frequency response function)" if kind.name == "frf" else "function type 1 (time response)"
        raise IngestError("Wrong function type", f"the UFF records have function type {ftype} ({fname}); kind {kind.name!r} needs {need}")
    return ftype, is_time


def _record_channels(sets: list[dict[str, Any]], *, is_time: bool,
                     warnings: list[str]) -> tuple[dict[str, np.ndarray], dict[str, str], list[dict[str, Any]], np.ndarray]:
    """One channel per record (an FRF's, or a complex time record's, as ``_re`` and ``_im``),
    named by its response (and reference) DOF, with its unit; the records' identification;
    their one abscissa."""
    records: list[dict[str, Any]] = []
    columns: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    abscissa = None
    used: dict[str, int] = {}
    for k, s in enumerate(sets):
        data = np.asarray(s.get("data"))
        x = np.asarray(s.get("x"), dtype=np.float64)
        n = int(s.get("num_pts", -1))
        if data.ndim != 1 or len(data) != n or len(x) != n:
            raise IngestError("Corrupt UFF", f"record {k + 1} declares {n} points but holds {len(data)} values")
        if abscissa is None:
            abscissa = x
        elif len(x) != len(abscissa) or not np.allclose(x, abscissa, rtol=1e-9, atol=0.0):
            raise IngestError("Mismatched UFF records", f"record {k + 1} has a different abscissa from record 1; one dataset needs one time/frequency axis")
        rsp = _label(int(s.get("rsp_node", 0)), int(s.get("rsp_dir", 0)), s.get("rsp_ent_name", ""))
        ref = _label(int(s.get("ref_node", 0)), int(s.get("ref_dir", 0)), s.get("ref_ent_name", ""))
        if is_time:
            base = rsp
        else:
            base = f"{rsp}/{ref}" if rsp and ref else rsp
        base = (base or str(s.get("id1", "")).strip() or f"record{k + 1}").replace(",", "_")
        count = used.get(base, 0) + 1
        used[base] = count
        name = base if count == 1 else f"{base}#{count}"
        if count > 1:
            warnings.append(f"UFF record {k + 1} repeats DOF {base!r}; its channel is named {name!r}")
        unit = _unit(s.get("ordinate_axis_units_lab", ""))
        if is_time and np.iscomplexobj(data):
            z = data.astype(np.complex128)
            columns[f"{name}_re"], columns[f"{name}_im"] = z.real.copy(), z.imag.copy()
            units[f"{name}_re"] = units[f"{name}_im"] = unit
            warnings.append(f"UFF record {k + 1} ({name!r}) is a time response of complex values (ordinate data type "
                            f"{s.get('ord_data_type')}); stored as two channels, {name}_re and {name}_im")
        elif is_time:
            columns[name] = np.asarray(data, dtype=np.float64)
            units[name] = unit
        else:
            z = data.astype(np.complex128)
            columns[f"{name}_re"], columns[f"{name}_im"] = z.real.copy(), z.imag.copy()
            units[f"{name}_re"] = units[f"{name}_im"] = unit
        records.append({
            "channel": name, "id1": s.get("id1"), "id2": s.get("id2"), "id3": s.get("id3"), "id4": s.get("id4"),
            "id5": s.get("id5"), "rsp_node": s.get("rsp_node"), "rsp_dir": s.get("rsp_dir"), "ref_node": s.get("ref_node"),
            "ref_dir": s.get("ref_dir"), "ordinate_label": s.get("ordinate_axis_lab"), "ordinate_unit": s.get("ordinate_axis_units_lab"),
        })
    assert abscissa is not None
    return columns, units, records, abscissa
