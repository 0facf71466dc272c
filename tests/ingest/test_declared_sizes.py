"""Declared sizes checked before reading, in the corners the first checks missed: MATLAB text
(``char`` variables, ``units`` and struct fields), MAT v5 struct contents, TDMS properties,
files whose headers cannot be read (refused, never read unchecked), and ``meta`` as stored.

Every file is written by the real writer library (h5py, scipy.io.savemat, npTDMS) and is a
few kB that would have cost hundreds of MB once read.
"""

from __future__ import annotations

import struct

import h5py
import numpy as np
import pytest
import scipy.io
from nptdms import ChannelObject, TdmsWriter

from ddfs.ingest import IngestError, IngestLimits, parse_file
from tests.ingest.writers import write_mat73

T = np.arange(64) * 1e-3


def _refused(path, *, limits: IngestLimits = IngestLimits(), kind: str = "hammer", meta: dict | None = None) -> IngestError:
    with pytest.raises(IngestError) as info:
        parse_file(path, filename=path.name, kind=kind, meta=meta or {}, limits=limits)
    return info.value


def _mat73_header(path) -> None:
    with open(path, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5 schema 1.00 .".ljust(116, b" "))


def _huge_char(group, name: str, n: int) -> None:
    """A v7.3 ``char`` of ``n`` elements that was never written: gzip-compressed chunks of one
    fill value, a few bytes on disk, ``n`` characters once read."""
    ds = group.create_dataset(name, shape=(1, n), dtype="u2", chunks=(1, 1 << 20), compression="gzip", fillvalue=ord("a"))
    ds.attrs["MATLAB_class"] = np.bytes_("char")


def test_a_small_v73_file_with_a_150_million_character_char_is_refused_unread(tmp_path):
    path = tmp_path / "notes.mat"
    write_mat73(path, {"time": T, "force": np.sin(T), "acc": np.cos(T)})
    with h5py.File(path, "a") as fh:
        _huge_char(fh, "notes", 150_000_000)
    assert path.stat().st_size < 10_000
    err = _refused(path)
    assert err.status == 413
    assert "declares 150000000 characters of text" in err.detail and "(DDFS_MAX_META_KB)" in err.detail


def test_v73_units_fields_and_struct_fields_are_checked(tmp_path):
    units = tmp_path / "units.mat"
    write_mat73(units, {"time": T, "force": np.sin(T), "acc": np.cos(T)})
    with h5py.File(units, "a") as fh:
        group = fh.create_group("units")
        group.attrs["MATLAB_class"] = np.bytes_("struct")
        _huge_char(group, "force", 10_000_000)
    err = _refused(units)
    assert err.status == 413 and "up to variable 'units.force'" in err.detail

    fields = tmp_path / "fields.mat"
    with h5py.File(fields, "w", userblock_size=512) as fh:
        run = fh.create_group("run")
        run.attrs["MATLAB_class"] = np.bytes_("struct")
        for j in range(300):
            run.create_dataset(f"s{j}", data=np.array([[float(j)]])).attrs["MATLAB_class"] = np.bytes_("double")
    _mat73_header(fields)
    err = _refused(fields)
    assert err.status == 422 and "struct 'run' of the .mat file (300 fields) has 300 channels" in err.detail


def test_mat5_char_variables_and_struct_contents_are_checked(tmp_path):
    text = tmp_path / "text.mat"
    scipy.io.savemat(text, {"time": T, "force": np.sin(T), "acc": np.cos(T), "notes": "x" * 400_000}, do_compression=True)
    assert text.stat().st_size < 10_000
    err = _refused(text)
    assert err.status == 413 and "char variables declares 400000 characters" in err.detail

    # A struct is one 1 x 1 variable to the headers; its fields' size is in its element's tag.
    nested = tmp_path / "nested.mat"
    scipy.io.savemat(nested, {"run": {"time": np.zeros(2**21), "force": np.zeros(2**21), "acc": np.zeros(2**21)}},
                     do_compression=True)
    assert nested.stat().st_size < 200_000
    err = _refused(nested, limits=IngestLimits(max_decoded_bytes=8 << 20))
    assert err.status == 413 and "the .mat file declares 48 MiB of data; at most 8 MiB" in err.detail


def test_mat5_and_tdms_whose_headers_cannot_be_read_are_refused_not_read(tmp_path):
    good = tmp_path / "good.mat"
    scipy.io.savemat(good, {"time": T, "force": np.sin(T), "acc": np.cos(T)}, do_compression=True)
    raw = good.read_bytes()
    bad = tmp_path / "bad.mat"
    bad.write_bytes(raw[:128] + struct.pack("<II", 14, 10**9) + raw[136:])  # a variable's tag claims 1 GB
    err = _refused(bad)
    assert err.status == 422 and "variable headers cannot be read" in err.detail and "it is not read" in err.detail

    tdms = tmp_path / "good.tdms"
    with TdmsWriter(str(tdms)) as writer:
        writer.write_segment([ChannelObject("g", c, np.sin(T)) for c in ("time", "force", "acc")])
    damaged = bytearray(tdms.read_bytes())
    damaged[32:36] = b"\xff\xff\xff\x7f"  # the first object's path length
    broken = tmp_path / "broken.tdms"
    broken.write_bytes(bytes(damaged))
    err = _refused(broken)
    assert err.status == 422 and "could not read the file's metadata" in err.detail and "it is not read" in err.detail


def test_tdms_property_text_is_checked_before_the_data(tmp_path):
    path = tmp_path / "props.tdms"
    with TdmsWriter(str(path)) as writer:
        writer.write_segment([ChannelObject("g", c, np.sin(T), properties={"comment": "c" * 5000}) for c in ("time", "force", "acc")])
    err = _refused(path, limits=IngestLimits(max_meta_bytes=4096))
    assert err.status == 413 and "the TDMS file's properties declares" in err.detail


def test_meta_as_stored_has_a_limit(tmp_path):
    path = tmp_path / "run.csv"
    comments = "".join(f"# operator note {j}: {'n' * 60}\n" for j in range(100))
    path.write_text(comments + "time [s],force [N],acc [m/s^2]\n" + "".join(f"{t},{t},{t}\n" for t in T))
    limits = IngestLimits(max_meta_bytes=4096)
    err = _refused(path, limits=limits)
    assert err.status == 413 and "KiB as JSON; at most 4 KiB are accepted (DDFS_MAX_META_KB)" in err.detail
    # The caller's meta counts too: it is merged into what is stored.
    plain = tmp_path / "plain.csv"
    plain.write_text("time [s],force [N],acc [m/s^2]\n" + "".join(f"{t},{t},{t}\n" for t in T))
    assert parse_file(plain, filename="plain.csv", kind="hammer", limits=limits).meta
    err = _refused(plain, limits=limits, meta={"operator": "o" * 5000})
    assert err.status == 413 and "DDFS_MAX_META_KB" in err.detail
