"""NI LabVIEW Measurement files (.lvm): lvm_read's own test files stored with the values
lvm_read reads, their header units, X0/Delta_X and decimal comma, and a file of several segments
(written here as NI's LabVIEW Measurement file specification lays them out) as one record."""

from __future__ import annotations

import lvm_read
import numpy as np
import pytest

from ddfs.ingest import parse_file
from ddfs.ingest.units import parse_unit
from tests.real_data import peer_files
from tests.tolerances import ROUND_OFF_RTOL

LVM_FILES = peer_files("lvm", "*.lvm")


def _theirs(path):
    # lvm_read's line parser, with no pickle cache read or written beside the file
    return lvm_read.read_str(path.read_bytes().decode("utf-8", errors="ignore"))


@pytest.mark.parametrize("path", LVM_FILES, ids=[p.name for p in LVM_FILES])
def test_every_lvm_read_file_is_stored_as_lvm_read_reads_it(path) -> None:
    parsed = parse_file(path, filename=path.name, kind="sweep_sine")
    m = parsed.measurement
    theirs = _theirs(path)[0]
    names = theirs["Channel names"][: theirs["data"].shape[1]]
    original = parsed.meta.get("original_units", {})
    stored = [n for n in m.names if n != "time"]
    assert len(stored) <= len([n for n in names if n not in ("X_Value", "Comment")])
    for j, name in enumerate(names):
        if name in ("X_Value", "Comment") or not np.isfinite(theirs["data"][:, j]).any():
            continue
        key = next(n for n in stored if n.replace("ã", "").replace("°", "") == name)  # lvm_read drops what is not UTF-8
        factor = parse_unit(original[key]).factor if key in original else 1.0
        np.testing.assert_array_equal(m[key], theirs["data"][:, j] * factor)
    assert np.all(np.diff(m["time"]) > 0)


def test_short_lvm_header_units_clock_and_decimal_comma() -> None:
    path = next(p for p in LVM_FILES if p.name == "short.lvm")
    parsed = parse_file(path, filename=path.name, kind="hammer")  # an impact record: the excitation is in newtons
    m = parsed.measurement
    assert m.names == ["time", "force", "Response (Trigger)"]
    assert (m.channel("force").unit, m.channel("Response (Trigger)").unit) == ("N", "m/s^2")
    np.testing.assert_array_equal(m["time"], 3.90625e-5 * np.arange(10))
    assert m.sample_rate == pytest.approx(25_600.0, rel=ROUND_OFF_RTOL)
    assert m["force"][0] == 0.914018  # written 0,914018
    assert parsed.meta["lvm"]["Decimal_Separator"] == ","


def test_units_in_words_and_x_columns_per_channel() -> None:
    path = next(p for p in LVM_FILES if p.name == "multi_time_column.lvm")
    m = parse_file(path, filename=path.name, kind="sweep_sine").measurement
    assert m.names == ["time", "Voltage", "Acceleration"]
    assert (m.channel("Voltage").unit, m.channel("Acceleration").unit) == ("V", "m/s^2")
    np.testing.assert_array_equal(m["time"], [0.0, 1.953125e-5, 3.90625e-5])


def test_comments_are_kept_beside_the_channels() -> None:
    path = next(p for p in LVM_FILES if p.name == "with_comments.lvm")
    parsed = parse_file(path, filename=path.name, kind="sweep_sine")
    assert parsed.meta["lvm"]["comments"][:2] == ["LOST COMMUNICATION", "OK"]
    assert "Temperatura (°C)" in parsed.measurement.names  # the file's Latin-1 degree sign


def _segment(start: str, x0: float, rows: list[tuple[float, float]]) -> str:
    body = "".join(f"\t{a:.6f}\t{b:.6f}\n".replace(".", ",") for a, b in rows)
    return (f"Channels\t2\t\t\nSamples\t{len(rows)}\t{len(rows)}\t\nDate\t2024/05/06\t2024/05/06\t\n"
            f"Time\t{start}\t{start}\t\nY_Unit_Label\tNewtons\tm/s^2\t\nX_Dimension\tTime\tTime\t\n"
            f"X0\t{x0:.16E}\t{x0:.16E}\t\n".replace(".", ",") + "Delta_X\t1,000000E-3\t1,000000E-3\t\n"
            "***End_of_Header***\t\t\t\nX_Value\tForce\tAcc\tComment\n" + body)


def test_several_segments_are_one_record_each_from_its_own_start(tmp_path) -> None:
    header = ("LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\nDecimal_Separator\t,\n"
              "Multi_Headings\tYes\nX_Columns\tNo\nTime_Pref\tAbsolute\nOperator\tlab\nDate\t2024/05/06\n"
              "Time\t10:00:00,0\n***End_of_Header***\t\n\t\n")
    first = [(k * 0.5, -k * 0.25) for k in range(5)]
    second = [(10 + k * 0.5, 5 - k * 0.25) for k in range(4)]
    text = header + _segment("10:00:00,0", 0.0, first) + "\t\n" + _segment("10:00:02,5", 0.0, second)
    path = tmp_path / "two_writes.lvm"
    path.write_text(text)
    theirs = lvm_read.read_str(text)
    assert theirs["Segments"] == 2
    parsed = parse_file(path, filename=path.name, kind="hammer")
    m = parsed.measurement
    np.testing.assert_array_equal(m["force"], np.concatenate([theirs[0]["data"][:, 0], theirs[1]["data"][:, 0]]))
    np.testing.assert_array_equal(m["time"], np.concatenate([1e-3 * np.arange(5), 2.5 + 1e-3 * np.arange(4)]))
    assert m.sample_rate is None  # the gap between the writes is kept: not one uniform record
    assert any("2 segments are one record" in w for w in parsed.warnings)
