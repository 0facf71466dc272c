"""Channels and results as MATLAB .mat files: v5 (scipy.io.savemat) where it fits, v7.3 (HDF5,
written with h5py in MATLAB's layout) beyond.

A dataset's file holds one variable per channel (a column vector; a ``<name>_re``/``<name>_im``
pair of equal units is one complex vector ``<name>``), a struct ``units`` with each variable's
SI unit as text (a dimensionless one has no field), ``sample_rate`` (Hz) when the record has one, and ``ddfs`` with what the
product knows of the dataset as JSON text. That is the layout :mod:`ddfs.ingest.mat_format`
reads, so the file comes back through ``ddfs import`` with the same channels and units.

A result's file holds the struct ``result``, its fields as MATLAB values (objects as structs,
lists of numbers as vectors, rectangular lists of lists as matrices, other lists as cell
arrays, null as []), a struct ``units`` mirroring it with the unit of every quantity (from the
kind's result model: ``units.modes.frequency_hz`` is ``'Hz'``), and ``ddfs`` (the job) as JSON
text. It is v5 too unless ``result`` reaches 2 GiB; in v7.3 a cell array is a dataset of
object references to its elements, kept in the group ``#refs#``, as MATLAB writes it.

MATLAB names hold letters, digits and ``_``, start with a letter and have at most 63
characters; other names are rewritten (``1:acc_c1_y`` -> ``x1_acc_c1_y``) and a struct
``names`` maps each rewritten variable to the channel it holds.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any, BinaryIO, Literal, Mapping

import numpy as np

__all__ = ["Version", "V5_MAX_VARIABLE_BYTES", "matlab_name", "choose_version", "result_version", "write_channels_mat",
           "write_result_mat", "schema_units"]

Version = Literal["auto", "5", "7.3"]
#: A v5 variable's size field is 32 bits; MATLAB itself saves variables of 2 GiB and more as v7.3.
V5_MAX_VARIABLE_BYTES = 2**31
MATLAB_NAME_LENGTH = 63
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def matlab_name(name: str) -> str:
    """``name`` as a MATLAB variable or field name (unchanged when it is one)."""
    if _NAME.match(name) and len(name) <= MATLAB_NAME_LENGTH:
        return name
    clean = re.sub(r"[^A-Za-z0-9_]", "_", name)
    if not clean or not clean[0].isalpha():
        clean = "x" + clean
    return clean[:MATLAB_NAME_LENGTH]


def _unique_names(names: list[str]) -> dict[str, str]:
    """Original -> MATLAB name, rewritten names made unique with a numbered suffix."""
    out: dict[str, str] = {}
    taken: set[str] = set()
    for name in names:
        candidate = base = matlab_name(name)
        k = 2
        while candidate in taken:
            suffix = f"_{k}"
            candidate = base[:MATLAB_NAME_LENGTH - len(suffix)] + suffix
            k += 1
        taken.add(candidate)
        out[name] = candidate
    return out


def _variables(columns: Mapping[str, np.ndarray], units: Mapping[str, str]) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """``{name: array}`` and their units, ``<n>_re``/``<n>_im`` pairs of one unit as complex ``<n>``."""
    variables: dict[str, np.ndarray] = {}
    var_units: dict[str, str] = {}
    paired = set()
    for name in columns:
        if name.endswith("_re") and f"{name[:-3]}_im" in columns and name[:-3] not in columns:
            base = name[:-3]
            re_, im_ = columns[name], columns[f"{base}_im"]
            if re_.shape == im_.shape and units.get(name, "") == units.get(f"{base}_im", ""):
                variables[base] = re_ + 1j * im_
                var_units[base] = units.get(name, "")
                paired |= {name, f"{base}_im"}
    for name, values in columns.items():
        if name not in paired:
            variables[name] = np.asarray(values, dtype=np.float64)
            var_units[name] = units.get(name, "")
    order = [n for n in columns if n not in paired or n.endswith("_re")]
    keyed = {(n[:-3] if n in paired else n): None for n in order}
    return {n: variables[n] for n in keyed}, {n: var_units[n] for n in keyed}


def choose_version(arrays: Mapping[str, np.ndarray], version: Version) -> Literal["5", "7.3"]:
    """``version``, or for ``"auto"`` v5 unless a variable reaches :data:`V5_MAX_VARIABLE_BYTES`."""
    if version in ("5", "7.3"):
        return version  # type: ignore[return-value]
    if version != "auto":
        raise ValueError(f"version must be 'auto', '5' or '7.3', got {version!r}")
    return "7.3" if any(a.nbytes >= V5_MAX_VARIABLE_BYTES for a in arrays.values()) else "5"


def write_channels_mat(out: BinaryIO | Path, columns: Mapping[str, np.ndarray], units: Mapping[str, str], *,
                       info: Mapping[str, Any], sample_rate: float | None = None, version: Version = "auto") -> Literal["5", "7.3"]:
    """Write a dataset's channels as a .mat file (layout in the module docstring).

    Parameters
    ----------
    out : binary file or Path
        Where to write (v7.3 needs a path: HDF5 writes through its own file handle).
    columns : mapping of str to numpy.ndarray
        Channel name -> 1-D float64 values.
    units : mapping of str to str
        Channel name -> SI unit ("" when dimensionless).
    info : mapping
        What the product knows of the dataset (id, kind, name, rig, meta ...), written as JSON.
    sample_rate : float, optional
        Hz, written as the scalar ``sample_rate``.
    version : {"auto", "5", "7.3"}

    Returns
    -------
    str
        The version written.
    """
    variables, var_units = _variables(columns, units)
    names = _unique_names(list(variables))
    arrays = {names[n]: v for n, v in variables.items()}
    chosen = choose_version(arrays, version)
    # a dimensionless channel has no field: MATLAB's '' reads back as an empty array, not text
    unit_struct = {names[n]: u for n, u in var_units.items() if u}
    renamed = {m: n for n, m in names.items() if m != n}
    text = {"ddfs": json.dumps(dict(info), default=str, sort_keys=True)}
    scalars = {"sample_rate": float(sample_rate)} if sample_rate else {}
    contents: dict[str, Any] = {**{k: v.reshape(-1, 1) for k, v in arrays.items()}, **text, **scalars}
    if unit_struct:
        contents["units"] = unit_struct
    if renamed:
        contents["names"] = renamed
    if chosen == "5":
        import scipy.io

        scipy.io.savemat(out, contents, format="5", long_field_names=True, do_compression=False, oned_as="column")
    else:
        _write_v73(out, contents)
    return chosen


def _write_v73(out: BinaryIO | Path, contents: Mapping[str, Any]) -> None:
    """Variables as scipy.io.savemat takes them, written as a v7.3 file."""
    if not isinstance(out, Path):
        raise TypeError("a v7.3 .mat file is written to a path")
    with _Mat73(out) as mat:
        for name, value in contents.items():
            mat.value(mat.root, name, value)


class _Mat73:
    """An HDF5 file in MATLAB's v7.3 layout: a 512-byte header block, every variable with its
    ``MATLAB_class``, arrays stored transposed (MATLAB is column-major), chars as uint16,
    structs as groups with ``MATLAB_fields``."""

    HEADER_BYTES = 512

    def __init__(self, path: Path):
        import h5py

        self._h5py = h5py
        self.path = path
        self.file = h5py.File(str(path), "w", userblock_size=self.HEADER_BYTES, libver="earliest")
        self.root = self.file

    def __enter__(self) -> "_Mat73":
        return self

    def __exit__(self, *exc) -> None:
        self.file.close()
        if exc[0] is None:
            stamp = time.strftime("%a %b %d %H:%M:%S %Y", time.gmtime())
            text = f"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: {stamp} HDF5 schema 1.00 .".ljust(116).encode("ascii")
            header = text + b"\x00" * 8 + b"\x00\x02" + b"IM"
            with self.path.open("r+b") as fh:
                fh.write(header.ljust(self.HEADER_BYTES, b"\x00"))

    def char(self, parent, name: str, text: str) -> None:
        codes = np.frombuffer(text.encode("utf-16-le"), dtype="<u2").reshape(-1, 1) if text else np.zeros((2,), dtype="<u8")
        ds = parent.create_dataset(name, data=codes)
        ds.attrs["MATLAB_class"] = np.bytes_("char")
        if text:
            ds.attrs["MATLAB_int_decode"] = np.int32(2)
        else:
            ds.attrs["MATLAB_empty"] = np.uint8(1)

    def struct(self, name: str, fields: Mapping[str, str]) -> None:
        self.value(self.root, name, dict(fields))

    def _fields(self, group, names: list[str]) -> None:
        group.attrs["MATLAB_class"] = np.bytes_("struct")
        vlen = self._h5py.vlen_dtype(np.dtype("S1"))
        encoded = np.empty(len(names), dtype=object)
        for k, field in enumerate(names):
            encoded[k] = np.array(list(field), dtype="S1")
        group.attrs.create("MATLAB_fields", encoded, dtype=vlen)

    def value(self, parent, name: str, value: Any) -> Any:
        """Write one value as :func:`matlab_value` makes it (what scipy.io.savemat would write
        as v5) under ``name`` in ``parent``; returns the dataset or group written."""
        if isinstance(value, Mapping):
            group = parent.create_group(name)
            self._fields(group, list(value))
            for field, item in value.items():
                self.value(group, field, item)
            return group
        if isinstance(value, str):
            self.char(parent, name, value)
            return parent[name]
        if isinstance(value, np.bool_):
            ds = parent.create_dataset(name, data=np.array([[value]], dtype=np.uint8))
            ds.attrs["MATLAB_class"] = np.bytes_("logical")
            ds.attrs["MATLAB_int_decode"] = np.int32(1)
            return ds
        if isinstance(value, np.ndarray) and value.dtype == object:  # a cell array
            refs = self.root.require_group("#refs#")
            targets = np.empty(value.T.shape, dtype=self._h5py.ref_dtype)
            for index in np.ndindex(value.shape):
                item = self.value(refs, f"c{len(refs)}", value[index])
                targets[index[::-1]] = item.ref
            ds = parent.create_dataset(name, data=targets)
            ds.attrs["MATLAB_class"] = np.bytes_("cell")
            return ds
        values = np.atleast_2d(np.asarray(value))
        if values.size == 0:  # MATLAB's []: the dimensions as the data, flagged empty
            ds = parent.create_dataset(name, data=np.array(values.shape, dtype=np.uint64))
            ds.attrs["MATLAB_empty"] = np.uint8(1)
        elif np.iscomplexobj(values):  # MATLAB's complex double: a compound of real and imag
            compound = np.empty(values.T.shape, dtype=[("real", "<f8"), ("imag", "<f8")])
            compound["real"], compound["imag"] = values.T.real, values.T.imag
            ds = parent.create_dataset(name, data=compound)
        else:
            ds = parent.create_dataset(name, data=np.asarray(values.T, dtype=np.float64))  # MATLAB is column-major
        ds.attrs["MATLAB_class"] = np.bytes_("double")
        return ds


# -- results ------------------------------------------------------------------------------------


def _is_number(v: Any) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def matlab_value(value: Any) -> Any:
    """A JSON value as what scipy.io.savemat writes as the matching MATLAB value."""
    if value is None:
        return np.empty((0, 0))
    if isinstance(value, bool):
        return np.bool_(value)
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        names = _unique_names([str(k) for k in value])
        return {names[str(k)]: matlab_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        items = list(value)
        if items and all(_is_number(v) for v in items):
            return np.array([np.nan if v is None else float(v) for v in items], dtype=np.float64).reshape(1, -1)
        if (items and all(isinstance(r, (list, tuple)) and r and all(_is_number(v) for v in r) for r in items)
                and len({len(r) for r in items}) == 1):
            return np.array([[np.nan if v is None else float(v) for v in r] for r in items], dtype=np.float64)
        cell = np.empty((1, len(items)), dtype=object)
        for k, v in enumerate(items):
            cell[0, k] = matlab_value(v)
        return cell
    raise TypeError(f"cannot write a {type(value).__name__} into a .mat file")


def schema_units(schema: Mapping[str, Any]) -> dict[str, Any]:
    """The units a result model declares (``"unit"`` in a field's JSON Schema), mirroring the
    result: ``{"modes": {"frequency_hz": "Hz", ...}, "window_tau_s": "s"}``; the units of a
    list's or a mapping's items are given for the list or mapping."""
    defs = schema.get("$defs", {})

    def resolve(s: Mapping[str, Any]) -> Mapping[str, Any]:
        seen = 0
        while "$ref" in s and seen < 50:
            s = {**defs.get(s["$ref"].rsplit("/", 1)[-1], {}), **{k: v for k, v in s.items() if k != "$ref"}}
            seen += 1
        return s

    def walk(s: Mapping[str, Any], depth: int) -> Any:
        if depth > 30:
            return None
        if "unit" in s:
            return s["unit"]
        s = resolve(s)
        if "unit" in s:
            return s["unit"]
        for key in ("anyOf", "oneOf"):
            for option in s.get(key, []):
                found = walk(option, depth + 1)
                if found not in (None, {}):
                    return found
        if isinstance(s.get("properties"), Mapping):
            out = {k: walk(p, depth + 1) for k, p in s["properties"].items()}
            return {k: v for k, v in out.items() if v not in (None, {})}
        if isinstance(s.get("items"), Mapping):
            return walk(s["items"], depth + 1)
        if isinstance(s.get("additionalProperties"), Mapping):
            return walk(s["additionalProperties"], depth + 1)
        return None

    found = walk(schema, 0)
    return found if isinstance(found, dict) else {}


def _value_bytes(value: Any) -> int:
    """What a :func:`matlab_value` takes in a v5 file, at least (its arrays' and texts' bytes)."""
    if isinstance(value, Mapping):
        return sum(_value_bytes(v) for v in value.values())
    if isinstance(value, str):
        return 2 * len(value)
    if isinstance(value, np.ndarray) and value.dtype == object:
        return sum(_value_bytes(v) for v in value.flat)
    return int(np.asarray(value).nbytes)


def result_version(value: Any, version: Version) -> Literal["5", "7.3"]:
    """``version``, or for ``"auto"`` v5 unless the variable ``value`` (a :func:`matlab_value`)
    reaches :data:`V5_MAX_VARIABLE_BYTES`: in v5 a struct is one variable, its size one field."""
    if version in ("5", "7.3"):
        return version  # type: ignore[return-value]
    if version != "auto":
        raise ValueError(f"version must be 'auto', '5' or '7.3', got {version!r}")
    return "7.3" if _value_bytes(value) >= V5_MAX_VARIABLE_BYTES else "5"


def write_result_mat(out: BinaryIO | Path, result: Mapping[str, Any], *, units: Mapping[str, Any], info: Mapping[str, Any],
                     version: Version = "auto") -> Literal["5", "7.3"]:
    """Write a job's result as a .mat file: v5 where it fits, v7.3 beyond (layout in the module
    docstring).

    Parameters
    ----------
    out : binary file or Path
        Where to write (v7.3 needs a path: HDF5 writes through its own file handle).
    result : mapping
        The result as JSON (its kind's model dumped).
    units : mapping
        :func:`schema_units` of the kind's result model.
    info : mapping
        The job (id, kind, rig, datasets, status ...), written as JSON text ``ddfs``.
    version : {"auto", "5", "7.3"}

    Returns
    -------
    str
        The version written.
    """
    value = matlab_value(dict(result))
    contents = {"result": value, "units": matlab_value(dict(units)) if units else np.empty((0, 0)),
                "ddfs": json.dumps(dict(info), default=str, sort_keys=True)}
    chosen = result_version(value, version)
    if chosen == "5":
        import scipy.io

        scipy.io.savemat(out, contents, format="5", long_field_names=True, do_compression=True, oned_as="row")
    else:
        _write_v73(out, contents)
    return chosen
