"""Regenerate the bad-file corpus and its manifest ``expected.json``.

Run from the repository root: ``python -m tests.ingest.bad_files.make_corpus``. Every file
is written here (text ones too, so the corpus can be rebuilt from this script alone);
binary ones (TDMS, UFF, .mat, encodings) use the real writer libraries and are then
damaged the way real files get damaged (truncation, wrong content, objects). The files are
committed; ``tests/ingest/test_bad_files.py`` checks each gives its status and message.
"""

from __future__ import annotations

import json
import pathlib

import h5py
import numpy as np
import pyuff
from scipy.io.matlab import MatlabObject

from tests.ingest.writers import uff58_frf_record, uff58_time_record, write_mat5, write_tdms, write_uff

HERE = pathlib.Path(__file__).parent
CASES: list[dict] = []


def case(name: str, kind: str, status: int, contains: str, meta: dict | None = None) -> pathlib.Path:
    CASES.append({"file": name, "kind": kind, "meta": meta or {}, "status": status, "contains": contains})
    return HERE / name


def text(name: str, body: str, kind: str, status: int, contains: str, meta: dict | None = None) -> None:
    case(name, kind, status, contains, meta).write_bytes(body.encode("utf-8"))


def build() -> None:
    t = np.arange(8) * 1e-3
    # --- CSV content -----------------------------------------------------------------
    case("empty.csv", "hammer", 422, "empty").write_bytes(b"")
    text("blank_lines_only.csv", "\n\n  \n", "hammer", 422, "empty")
    text("header_only.csv", "time,force,acc\n", "hammer", 422, "no data rows")
    text("missing_force.csv", "time,velocity,Fz\n0,0.01,3\n0.1,0.01,3\n", "friction", 422,
         "column 'force' is required for kind 'friction'; columns found: time, velocity, Fz, axis")
    text("missing_force_axis_given.csv", "time,velocity,Fz\n0,0.01,3\n0.1,0.01,3\n", "friction", 422,
         "columns found: time, velocity, Fz", {"axis": "y1"})
    text("non_numeric.csv", "time,force,acc\n0,1,2\n0.001,1,abc\n0.002,1,2\n", "hammer", 422,
         "line 3, column 'acc': 'abc' is not a number")
    text("non_numeric_semicolon.csv", "time;force;acc\n0,0;1,5;2\n0,001;x;2\n", "hammer", 422, "line 3, column 'force'")
    text("ragged_short.csv", "time,force,acc\n0,1,2\n0.001,1\n0.002,1,2\n", "hammer", 422, "line 3 has 2 field(s) but the header has 3")
    text("ragged_long.csv", "time,force,acc\n0,1,2\n0.001,1,2\n0.002,1,2,7\n", "hammer", 422, "line 4 has 4 field(s)")
    text("time_duplicate.csv", "time,force,acc\n0,1,2\n0.001,1,2\n0.001,1,2\n", "hammer", 422, "duplicate time 0.001")
    text("time_decreasing.csv", "time,force,acc\n0,1,2\n0.002,1,2\n0.001,1,2\n", "hammer", 422, "decreasing time")
    text("nan_required.csv", "time,force,acc\n0,1,2\n0.001,,2\n0.002,1,2\n", "hammer", 422, "NaN in required channel 'force' at data row 2 (line 3)")
    text("inf_time.csv", "time,force,acc\n0,1,2\ninf,1,2\n", "hammer", 422, "infinite value in required channel 'time'")
    text("unknown_unit.csv", "time [s],position [furlong],theta_gx [urad]\n0,1,2\n0.1,1,2\n", "pitch_error", 422, "unit 'furlong' of column 'position'")
    text("wrong_unit.csv", "time [s],force [mm],acc [g]\n0,1,2\n0.1,1,2\n", "hammer", 422, "is in 'mm' (m) but kind 'hammer' needs N")
    text("unknown_kind.csv", "time,force\n0,1\n", "vibration", 422, "is not one of: friction, sweep_sine, hammer")
    text("bad_axis.csv", "axis,velocity,force\ny1,0.01,3\ny3,0.01,3\n", "friction", 422, "axis must be y1/y2 or 1/2, got 'y3'")
    text("sweep_missing_input.csv", "time,force,acc\n0,1,2\n0.001,1,2\n", "sweep_sine", 422, "meta.inputs names 'shaker'",
         {"inputs": ["shaker"], "outputs": ["acc"]})
    text("bad_meta_columns.csv", "time,force,acc\n0,1,2\n", "hammer", 422, "meta.columns must map", {"columns": "force"})
    text("bad_meta_zg.csv", "time,position,theta_gx\n0,1,2\n", "pitch_error", 422, "meta.Z_g must be a finite number", {"Z_g": "high"})
    text("meta_columns_unknown.csv", "time,force,acc\n0,1,2\n", "hammer", 422, "meta.columns names column(s) 'Kraft'", {"columns": {"Kraft": "force"}})
    text("frf_lonely_re.csv", "frequency,H11_re,H12_re,H12_im\n1,1,1,1\n2,1,1,1\n", "frf", 422, "'H11_re' has no partner")
    text("frf_frequency_not_increasing.csv", "frequency,H_re,H_im\n1,1,1\n3,1,1\n2,1,1\n", "frf", 422, "frequency must increase strictly")
    text("modal_bad_mode.csv", "mode,frequency\n1,48.4\n1.5,147.5\n", "modal_table", 422, "whole numbers")
    # --- encodings -------------------------------------------------------------------
    # Not UTF-8 is read as Windows-1252 unless an encoding is given: here UTF-8 is.
    case("latin1.csv", "pitch_error", 422, "at offset 19 is not valid UTF-8", {"encoding": "utf-8"}).write_bytes(
        "time [s],position [\u00b5m],theta_gx\n0,1,2\n".encode("latin-1"))
    case("nul_bytes.csv", "hammer", 422, "NUL characters").write_bytes(b"time,force,acc\n0,1,2\n0.001,\x00\x00,2\n")
    # --- formats not accepted --------------------------------------------------------
    case("spreadsheet.xlsx", "hammer", 415, "export the sheet as CSV").write_bytes(b"PK\x03\x04" + bytes(60))
    case("data.parquet", "hammer", 415, "extension '.parquet'").write_bytes(b"PAR1" + bytes(40))
    # --- TDMS ------------------------------------------------------------------------
    good = HERE / "_tmp.tdms"
    write_tdms(good, {"run": {"force": (np.ones(8), {"unit_string": "N", "wf_increment": 1e-3}),
                              "acc": (np.ones(8), {"unit_string": "m/s^2", "wf_increment": 1e-3})}})
    raw = good.read_bytes()
    case("truncated.tdms", "hammer", 422, "TDMS file: it is empty, truncated or corrupt").write_bytes(raw[: len(raw) // 2])
    case("garbage_after_leadin.tdms", "hammer", 422, "TDMS file: it is empty, truncated or corrupt").write_bytes(b"TDSm" + bytes(range(256)) * 4)
    text("not_tdms.tdms", "time,force\n0,1\n", "hammer", 422, "lead-in 'TDSm'")
    write_tdms(case("groups_without_numbers.tdms", "hammer", 422, "none of the TDMS file's groups 'run1', 'run2' has a numeric channel"),
               {"run1": {"operator": (np.array(["ada", "bob"]), {})}, "run2": {"note": (np.array(["x"]), {})}})
    write_tdms(case("unknown_group.tdms", "hammer", 422, "'run9' (meta.group or the group setting) is not in the file; groups: run1", {"group": "run9"}),
               {"run1": {"force": (np.ones(8), {})}})
    write_tdms(case("ragged_channels.tdms", "hammer", 422, "same length"),
               {"run": {"force": (np.ones(8), {"wf_increment": 1e-3}), "acc": (np.ones(5), {"wf_increment": 1e-3})}})
    good.unlink()
    # --- UFF -------------------------------------------------------------------------
    tmp = HERE / "_tmp.uff"
    write_uff(tmp, [uff58_time_record("acc", 1, 3, np.sin(t * 100), 1e-3, "m/s^2", binary=True)])
    raw = tmp.read_bytes()
    case("truncated_58b.uff", "hammer", 422, "UFF").write_bytes(raw[: int(len(raw) * 0.7)])
    tmp.unlink()
    case("garbage.uff", "hammer", 422, "UFF").write_bytes(b"    -1\n    58\n" + b"\xff\xfe garbage \x00" * 20)
    f = np.arange(1.0, 9.0)
    write_uff(case("psd_as_frf.uff", "frf", 422, "function type 9 (power spectral density)"),
              [uff58_frf_record(1, 1, f, np.ones(8) + 0j, binary=False, func_type=9)])
    write_uff(case("frf_as_hammer.uff", "hammer", 422, "function type 4 (frequency response function)"),
              [uff58_frf_record(1, 1, f, np.ones(8) + 0j, binary=False)])
    geometry = pyuff.prepare_15(node_nums=[1, 2], def_cs=[0, 0], disp_cs=[0, 0], color=[0, 0], x=[0.0, 1.0], y=[0.0, 0.0], z=[0.0, 0.0])
    write_uff(case("geometry_only.uff", "frf", 422, "no dataset 58"), [geometry])
    # --- MATLAB ----------------------------------------------------------------------
    cell = np.empty((1, 2), dtype=object)
    cell[0, 0], cell[0, 1] = np.ones(3), "text"
    write_mat5(case("cell.mat", "hammer", 422, "'channels' in the mat5 file is a cell array"), {"time": t, "channels": cell})
    obj = MatlabObject(np.array([(1.0,)], dtype=[("gain", "O")]), "Sensor")
    write_mat5(case("object.mat", "hammer", 422, "an object of class 'Sensor'"), {"time": t, "sensor": obj})
    write_mat5(case("ragged.mat", "hammer", 422, "same length"), {"time": t, "force": np.ones(5), "acc": np.ones(8)})
    case("corrupt.mat", "hammer", 422, "variable headers cannot be read").write_bytes(b"MATLAB 5.0 MAT-file".ljust(128, b" ") + bytes(range(200)))
    path = case("cell_v73.mat", "hammer", 422, "cell array (object references)")
    with h5py.File(path, "w", userblock_size=512) as fh:
        target = fh.create_group("#refs#").create_dataset("a", data=np.ones((1, 8)))
        refs = fh.create_dataset("channels", data=np.array([[target.ref]]), dtype=h5py.ref_dtype)
        refs.attrs["MATLAB_class"] = np.bytes_("cell")
        ds = fh.create_dataset("time", data=t.reshape(1, -1))
        ds.attrs["MATLAB_class"] = np.bytes_("double")
    with open(path, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5 schema 1.00 .".ljust(116, b" "))
    # --- text FRF --------------------------------------------------------------------
    text("frf_no_step.txt", "(1+2j)\n(3-1j)\n", "frf", 422, "give the frequency step")
    text("frf_bad_literal.txt", "(1+2j)\n(3-1j)\n__import__('os')\n", "frf", 422, "line 3", {"frequency_step": 1.0})
    text("frf_text_wrong_kind.txt", "(1+2j)\n(3-1j)\n", "hammer", 422, "upload it with kind 'frf'")
    # --- found in review: once accepted with data lost, or a crash ----------------------
    text("cr_line_ends.csv", "time,a\r0,1\r0.1,2\r", "sweep_sine", 422, "carriage return")
    text("extra_fields.csv", "time,a\n0,1,9\n0.1,2,9\n", "sweep_sine", 422, "more fields than the header")
    text("empty_axis_cell.csv", "axis,velocity,force\ny1,1,0.1\n,2,0.2\n", "friction", 422, "axis must be y1/y2")
    text("run_time_backwards.csv", "time,axis,velocity,force\n0,y1,1,1\n1,y1,1,1\n0.5,y1,1,1\n", "friction", 422, "time must increase")
    tdms_full = HERE / "_full.tdms"
    write_tdms(tdms_full, {"g": {"time": (t, {}), "force": (np.sin(t), {})}})
    case("truncated_tail.tdms", "hammer", 422, "the file is truncated").write_bytes(tdms_full.read_bytes()[:-7])
    tdms_full.unlink()
    uff_full = HERE / "_full.uff"
    write_uff(uff_full, [uff58_time_record(f"acc{i}", i, 3, np.sin(t * 100 * i), 1e-3, "m/s^2", binary=False) for i in (1, 2)])
    raw = uff_full.read_bytes()
    case("truncated_tail.uff", "hammer", 422, "truncated").write_bytes(raw[: len(raw) * 3 // 4])
    uff_full.unlink()
    # --- hostile: small files with a large cost (issue 14); refused before the work -------
    wide = ",".join(f"c{j}" for j in range(20_000))
    text("wide_20000_columns.csv", f"{wide}\n" + ",".join("1" for _ in range(20_000)) + "\n", "sweep_sine", 422,
         "has 20000 channels; at most 256 are accepted (DDFS_MAX_CHANNELS)")
    write_mat5(case("many_variables.mat", "hammer", 422, "the .mat file (300 variables) has 300 channels"),
               {f"v{j}": float(j) for j in range(300)})
    # A chunked, gzip-compressed HDF5 dataset that was never written: a few kB on disk,
    # 2 GiB of fill values once read.
    path = case("declared_2gib_v73.mat", "hammer", 413, "declares 2048 MiB of data; at most 1024 MiB are accepted (DDFS_MAX_DECODED_MB)")
    with h5py.File(path, "w", userblock_size=512) as fh:
        ds = fh.create_dataset("acc", shape=(1, 2**28), dtype="f8", chunks=(1, 2**20), compression="gzip")
        ds.attrs["MATLAB_class"] = np.bytes_("double")
    with open(path, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5 schema 1.00 .".ljust(116, b" "))
    (HERE / "expected.json").write_text(json.dumps(CASES, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    build()
    print(f"{len(CASES)} bad files written to {HERE}")
