"""Text exports read as their authors meant, from the file and the kind alone: what the import
settings detect (encoding, delimiter, decimal separator, preamble, header, units row, names,
time column, FRF layout), what a given setting changes, and the errors that still name the line
and column."""

from __future__ import annotations

import numpy as np
import pytest

from ddfs.ingest import IngestError, parse_file
from tests.ingest.exports import HEAD_BYTES, all_exports, crlf_across_the_head
from tests.tolerances import ROUND_OFF_RTOL, UNIT_CONVERSION_RTOL

EXPORTS = all_exports()


def _write(tmp_path, name: str, data: bytes | str):
    path = tmp_path / name
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


@pytest.mark.parametrize("export", EXPORTS, ids=[e.name for e in EXPORTS])
def test_an_export_is_read_as_written_from_the_file_and_its_kind(tmp_path, export) -> None:
    parsed = parse_file(_write(tmp_path, export.name, export.content), filename=export.name, kind=export.kind)
    m = parsed.measurement
    assert m.names == list(export.si)
    for name, values in export.si.items():
        np.testing.assert_array_equal(m[name], values)  # the digits written, parsed exactly
    if export.sample_rate:
        # the rate from the span of the stamps as printed: each end off the true k / fs by its printing's
        # rounding (the parsed stamps are the printed digits exactly), over the span
        true = np.arange(len(m["time"])) / export.sample_rate
        stamp_rtol = 2 * np.abs(m["time"] - true).max() / true[-1] + ROUND_OFF_RTOL
        assert m.sample_rate == pytest.approx(export.sample_rate, rel=stamp_rtol, abs=0)
    record = parsed.meta["import_settings"]
    assert record["format"] == "csv" and record["given"] == [] and "delimiter" in record["detected"]


def test_the_detected_settings_are_those_of_each_export(tmp_path) -> None:
    expected = {
        "roving_hammer_H11.txt": {"delimiter": "\t", "header": False, "skip_lines": 0},
        "impact_point3.txt": {"delimiter": "\t", "header": True, "skip_lines": 10, "time_column": 0},
        "slow_sweep.dat": {"delimiter": " ", "header": True, "skip_lines": 2, "comment_prefix": "#", "time_column": 0},
        "friction_run_07.csv": {"encoding": "utf-8-sig", "delimiter": ",", "time_column": 0},
        "Messung_Hammer_03.csv": {"encoding": "cp1252", "delimiter": ";", "decimal": ","},
        "sweep_crlf.csv": {"delimiter": ",", "decimal": "."},
    }
    for export in EXPORTS:
        settings = parse_file(_write(tmp_path, export.name, export.content), filename=export.name,
                              kind=export.kind).meta["import_settings"]["settings"]
        assert {k: settings[k] for k in expected[export.name]} == expected[export.name], export.name


def test_repeated_names_are_numbered_and_said(tmp_path) -> None:
    export = next(e for e in EXPORTS if e.name == "friction_run_07.csv")
    parsed = parse_file(_write(tmp_path, export.name, export.content), filename=export.name, kind="friction")
    assert "Force#2" in parsed.measurement.names
    assert any("'Force' appears again" in w and "'Force#2'" in w for w in parsed.warnings)
    columns = parsed.meta["import_settings"]["settings"]["columns"]
    assert [c["name"] for c in columns] == ["Timestamp", "Axis", "Velocity", "Force", "Force#2"]  # no BOM in the first


def test_a_cr_at_the_edge_of_the_head_is_a_line_end(tmp_path) -> None:
    export = crlf_across_the_head()
    assert export.content[HEAD_BYTES - 1: HEAD_BYTES] == b"\r"
    path = _write(tmp_path, export.name, export.content)
    assert parse_file(path, filename=export.name, kind="sweep_sine").measurement.channel("time").length == len(export.si["time"])
    # a CR alone inside the head is still an old Mac line end, named by its line
    with pytest.raises(IngestError, match="line 2 ends with a carriage return"):
        parse_file(_write(tmp_path, "mac.csv", b"time,a\r\n0,1\r1,2\r\n"), filename="mac.csv", kind="sweep_sine")


def test_an_frf_units_row_with_compound_units(tmp_path) -> None:
    body = "frequency,H11_re,H11_im\nHz,m/N,m/N\n" + "".join(f"{k},{0.1 * k:.2f},{-0.2 * k:.2f}\n" for k in range(1, 6))
    parsed = parse_file(_write(tmp_path, "h.csv", body), filename="h.csv", kind="frf")
    m = parsed.measurement
    assert m.channel("H11_re").unit == "m/N" and m.channel("H11_im").unit == "m/N" and m.channel("frequency").unit == "Hz"
    np.testing.assert_array_equal(m["H11_im"], [-0.2, -0.4, -0.6, -0.8, -1.0])
    assert parsed.meta["import_settings"]["settings"]["units_row"] is True
    # a compound unit with a scale is converted
    assert parse_file(_write(tmp_path, "s.csv", "time [s],acc [g/N]\n0,1\n1,2\n"), filename="s.csv",
                      kind="sweep_sine").measurement.channel("acc").unit == "m/s^2/N"


def test_frf_names_magnitude_phase_and_a_frequency_grid(tmp_path) -> None:
    f = np.arange(1.0, 6.0)
    h = (1 + 2j) / f
    rows = "".join(f"{a},{20 * np.log10(abs(z)):.12f},{np.degrees(np.angle(z)):.12f}\n" for a, z in zip(f, h))
    parsed = parse_file(_write(tmp_path, "mp.csv", "Freq [Hz],H1 Magnitude [dB],H1 Phase [deg]\n" + rows), filename="mp.csv", kind="frf")
    settings = parsed.meta["import_settings"]["settings"]
    assert (settings["frf_layout"], settings["magnitude"], settings["phase_unit"]) == ("mag_phase", "db", "deg")
    # printed to 12 decimals: 5e-13 dB is 6e-14 of the magnitude, 5e-13 deg 9e-15 rad of the phase
    np.testing.assert_allclose(parsed.measurement.complex("H1"), h, rtol=ROUND_OFF_RTOL)
    # Re/Im columns called Real and Imag; no frequency column but a grid from start and step
    body = "Real,Imag\n" + "".join(f"{float(z.real)!r},{float(z.imag)!r}\n" for z in h)
    parsed = parse_file(_write(tmp_path, "ri.csv", body), filename="ri.csv", kind="frf",
                        settings={"frequency_start": 1.0, "frequency_step": 1.0})
    np.testing.assert_array_equal(parsed.measurement["frequency"], f)
    np.testing.assert_array_equal(parsed.measurement.complex("H"), h)
    with pytest.raises(IngestError, match="or give the frequency step"):
        parse_file(_write(tmp_path, "ri.csv", body), filename="ri.csv", kind="frf")


def test_phase_in_radians_is_found_from_its_values(tmp_path) -> None:
    h = np.array([1 + 1j, -1 + 0.5j, 0.3 - 2j])
    body = "frequency,mag,phase\n" + "".join(f"{k + 1},{float(abs(z))!r},{float(np.angle(z))!r}\n" for k, z in enumerate(h))
    parsed = parse_file(_write(tmp_path, "r.csv", body), filename="r.csv", kind="frf")
    assert parsed.meta["import_settings"]["settings"]["phase_unit"] == "rad"
    np.testing.assert_allclose(parsed.measurement.complex("H"), h, rtol=ROUND_OFF_RTOL)


def test_a_time_channel_built_from_a_given_sample_rate(tmp_path) -> None:
    body = "force [N],acc [m/s^2]\n" + "".join(f"{k % 7},{k}\n" for k in range(100))
    path = _write(tmp_path, "n.csv", body)
    with pytest.raises(IngestError, match="or give the sample rate"):
        parse_file(path, filename="n.csv", kind="hammer")
    parsed = parse_file(path, filename="n.csv", kind="hammer", settings={"sample_rate": 2048.0, "time_start": 0.5})
    np.testing.assert_array_equal(parsed.measurement["time"], 0.5 + np.arange(100) / 2048.0)
    assert parsed.measurement.sample_rate == 2048.0
    assert parsed.meta["import_settings"]["given"] == ["sample_rate", "time_start"]


def test_given_settings_are_not_second_guessed(tmp_path) -> None:
    body = "Bench 3\nrun,7\ntime,force,acc\n0,1,2\n0.001,2,3\n"
    path = _write(tmp_path, "g.csv", body)
    parsed = parse_file(path, filename="g.csv", kind="hammer")
    assert parsed.meta["import_settings"]["settings"]["skip_lines"] == 2 and parsed.meta["csv"]["comments"] == ["Bench 3", "run,7"]
    renamed = parse_file(path, filename="g.csv", kind="hammer", settings={
        "skip_lines": 3, "header": False, "columns": [{"name": "t", "unit": "ms"}, {"name": "force", "unit": "kN"}, "acc"]})
    m = renamed.measurement
    np.testing.assert_allclose(m["time"], [0.0, 1e-6], rtol=UNIT_CONVERSION_RTOL)
    np.testing.assert_allclose(m["force"], [1e3, 2e3], rtol=UNIT_CONVERSION_RTOL)
    assert renamed.meta["column_map"] == {"t": "time"}
    with pytest.raises(IngestError, match="the settings name 2 column"):
        parse_file(path, filename="g.csv", kind="hammer", settings={"columns": ["time", "force"]})
    with pytest.raises(IngestError, match="settings.delimiter must be one of"):
        parse_file(path, filename="g.csv", kind="hammer", settings={"delimiter": "::"})
    with pytest.raises(IngestError, match="has no setting 'sep'"):
        parse_file(path, filename="g.csv", kind="hammer", settings={"sep": ","})


def test_header_less_columns_are_named_from_the_kind(tmp_path) -> None:
    path = _write(tmp_path, "q.csv", '"0","1.5","2"\n"0.001","1.25","3"\n')  # quoted numbers are data, not names
    parsed = parse_file(path, filename="q.csv", kind="hammer")
    assert parsed.measurement.names == ["time", "force", "column_3"]
    np.testing.assert_array_equal(parsed.measurement["force"], [1.5, 1.25])
    five = "".join(f"{k},{k},{k},{k},{k}\n" for k in range(1, 4))
    parsed = parse_file(_write(tmp_path, "five.csv", five), filename="five.csv", kind="frf")
    assert parsed.measurement.names == ["frequency", "H1_re", "H1_im", "H2_re", "H2_im"]


def test_bad_cells_are_still_named_by_line_and_column(tmp_path) -> None:
    body = "Vendor X\nSample rate: 1000 Hz\ntime;force;acc\n0,0;1,5;2\n0,001;1,5;2\n0,002;1,5;x\n0,003;1,5;2\n"
    with pytest.raises(IngestError, match="line 6, column 'acc': 'x' is not a number"):
        parse_file(_write(tmp_path, "b.csv", body), filename="b.csv", kind="hammer")
    body = "time,force,acc\n0,1,2\n0.001,1,2\n0.002,1\n"
    with pytest.raises(IngestError, match="line 4 has 2 field"):
        parse_file(_write(tmp_path, "r.csv", body), filename="r.csv", kind="hammer")


def test_a_csv_streamed_while_it_arrives_reads_as_the_whole_file(tmp_path) -> None:
    from tests.ingest.test_received import _parse_while_writing, _same

    export = next(e for e in EXPORTS if e.name == "impact_point3.txt")
    whole = parse_file(_write(tmp_path, "w.txt", export.content), filename="w.txt", kind="hammer")
    for hint in (None, ("hammer", {}), ("frf", {})):
        _same(_parse_while_writing(tmp_path / "impact.txt", export.content, kind="hammer", meta={}, hint=hint), whole)
