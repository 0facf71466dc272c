"""CSV variants: delimiters, unit headers and rows, encodings, renaming, axis labels, export round trip."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

from ddfs.ingest import KINDS, IngestError, measurement_to_csv, parse_file
from ddfs.science.measurement import Measurement
from tests.tolerances import ROUND_OFF_RTOL, UNIT_CONVERSION_RTOL


def _write(tmp_path: pathlib.Path, name: str, data: bytes | str) -> pathlib.Path:
    path = tmp_path / name
    path.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
    return path


def test_every_kind_documents_its_columns_in_si() -> None:
    assert set(KINDS) == {"friction", "sweep_sine", "hammer", "accel_run", "frf", "modal_table", "pitch_error", "sync_error"}
    for spec in KINDS.values():
        assert spec.description and spec.required
        assert all(c in spec.columns for layout in spec.layouts for c in layout)
        assert spec.to_dict()["required"] == list(spec.required)
    assert KINDS["friction"].columns["velocity"].unit == "m/s"
    assert KINDS["pitch_error"].columns["theta_gx"].unit == "rad"


@pytest.mark.parametrize("sep", [",", ";", "\t"])
def test_delimiters_are_sniffed(tmp_path, sep) -> None:
    body = sep.join(["time", "force", "acc"]) + "\n" + "\n".join(sep.join([f"{k * 1e-3}", "1.5", f"{k}"]) for k in range(5)) + "\n"
    parsed = parse_file(_write(tmp_path, "a.csv", body), filename="a.csv", kind="hammer")
    assert parsed.format == "csv" and parsed.measurement.names == ["time", "force", "acc"]
    np.testing.assert_array_equal(parsed.measurement["acc"], np.arange(5.0))
    assert parsed.measurement.sample_rate == pytest.approx(1000.0, rel=ROUND_OFF_RTOL)
    assert parsed.meta["sample_interval"] == pytest.approx(1e-3, rel=ROUND_OFF_RTOL)


def test_semicolon_with_decimal_comma(tmp_path) -> None:
    body = "time [ms];force [kN];acc [g]\n0,0;1,5;0,5\n1,0;2,5;1,0\n2,0;3,5;-1,0\n"
    m = parse_file(_write(tmp_path, "a.csv", body), filename="a.csv", kind="hammer").measurement
    np.testing.assert_allclose(m["time"], [0.0, 1e-3, 2e-3], rtol=UNIT_CONVERSION_RTOL)
    np.testing.assert_allclose(m["force"], [1500.0, 2500.0, 3500.0], rtol=UNIT_CONVERSION_RTOL)
    np.testing.assert_allclose(m["acc"], [0.5 * 9.80665, 9.80665, -9.80665], rtol=UNIT_CONVERSION_RTOL)
    assert m.channel("acc").unit == "m/s^2" and m.channel("force").unit == "N"


def test_units_row_and_parenthesised_units(tmp_path) -> None:
    body = "time,position,theta_gx,temp (degC)\ns,mm,urad,\n0,1,2,20\n0.5,2,4,21\n"
    parsed = parse_file(_write(tmp_path, "a.csv", body), filename="a.csv", kind="pitch_error", meta={"Z_g": 0.1, "X_g": 0.0})
    m = parsed.measurement
    np.testing.assert_allclose(m["position"], [1e-3, 2e-3], rtol=UNIT_CONVERSION_RTOL)
    np.testing.assert_allclose(m["theta_gx"], [2e-6, 4e-6], rtol=UNIT_CONVERSION_RTOL)
    assert parsed.meta["import_settings"]["settings"]["units_row"] is True
    assert parsed.meta["original_units"] == {"position": "mm", "theta_gx": "urad"}
    assert m.channel("temp").unit == "degC" and any("degC" in w for w in parsed.warnings)
    assert parsed.meta["Z_g"] == 0.1


@pytest.mark.parametrize("encoding,bom", [("utf-8", b"\xef\xbb\xbf"), ("utf-16-le", b"\xff\xfe"), ("utf-16-be", b"\xfe\xff")])
def test_boms_are_decoded(tmp_path, encoding, bom) -> None:
    body = "time [s],y1_ref [µm],y1 [µm],y2_ref [µm],y2 [µm]\n0,1,2,3,4\n0.1,1,2,3,4\n"
    path = _write(tmp_path, "a.csv", bom + body.encode(encoding))
    m = parse_file(path, filename="a.csv", kind="sync_error", meta={"X_g": 0.05, "controller": "CCSMC"}).measurement
    np.testing.assert_allclose(m["y2"], [4e-6, 4e-6], rtol=UNIT_CONVERSION_RTOL)
    assert m.names == ["time", "y1_ref", "y1", "y2_ref", "y2"]


def test_legacy_encodings_are_detected_or_given(tmp_path) -> None:
    path = _write(tmp_path, "a.csv", "time [s],position [µm],theta_gx\n0,1,2\n1,1,2\n".encode("cp1252"))
    parsed = parse_file(path, filename="a.csv", kind="pitch_error")  # not UTF-8: Windows-1252
    assert parsed.meta["import_settings"]["settings"]["encoding"] == "cp1252"
    assert "encoding" in parsed.meta["import_settings"]["detected"]
    assert parsed.measurement["position"][0] == pytest.approx(1e-6, rel=UNIT_CONVERSION_RTOL)
    for given in ({"meta": {"encoding": "cp1252"}}, {"settings": {"encoding": "cp1252"}}):
        record = parse_file(path, filename="a.csv", kind="pitch_error", **given).meta["import_settings"]
        assert record["settings"]["encoding"] == "cp1252" and "encoding" in record["given"]
    with pytest.raises(IngestError, match="offset 19"):
        parse_file(path, filename="a.csv", kind="pitch_error", settings={"encoding": "utf-8"})


def test_a_bad_byte_beyond_the_head_is_named_by_its_offset(tmp_path) -> None:
    body = b"time,force,acc\n" + b"".join(b"%d,1,2\n" % k for k in range(300_000))
    path = _write(tmp_path, "a.csv", body + b"300000,1,\xb5\n")
    assert len(body) > (1 << 20)  # beyond the head the encoding is chosen from
    with pytest.raises(IngestError, match=f"offset {len(body) + 9} is not valid UTF-8"):
        parse_file(path, filename="a.csv", kind="hammer")


def test_comment_lines_blank_lines_and_trailing_delimiters(tmp_path) -> None:
    body = "# rig: bench 1\n\ntime,force,acc,\n0,1,2,\n\n0.001,1,3,\n"
    parsed = parse_file(_write(tmp_path, "a.csv", body), filename="a.csv", kind="hammer")
    np.testing.assert_array_equal(parsed.measurement["acc"], [2.0, 3.0])
    assert parsed.meta["csv"]["comments"] == ["rig: bench 1"]


def test_friction_axis_labels_and_column_mapping(tmp_path) -> None:
    body = "Axis,v [mm/s],Friction [N]\ny1,5,10\ny2,5,11\n2,10,12\n1.0,10,9\n"
    parsed = parse_file(_write(tmp_path, "a.csv", body), filename="a.csv", kind="friction",
                        meta={"columns": {"v": "velocity", "Friction": "force"}})
    m = parsed.measurement
    np.testing.assert_array_equal(m["axis"], [1.0, 2.0, 2.0, 1.0])
    np.testing.assert_allclose(m["velocity"], [5e-3, 5e-3, 1e-2, 1e-2], rtol=UNIT_CONVERSION_RTOL)
    assert parsed.meta["column_map"] == {"Axis": "axis", "v": "velocity", "Friction": "force"}
    assert m.sample_rate is None


def test_meta_axis_supplies_a_missing_axis_column(tmp_path) -> None:
    body = "time,velocity,force\n0,0.01,3\n0.1,0.01,3\n"
    m = parse_file(_write(tmp_path, "a.csv", body), filename="a.csv", kind="friction", meta={"axis": "y2"}).measurement
    np.testing.assert_array_equal(m["axis"], [2.0, 2.0])


def test_non_uniform_time_gives_no_sample_rate_and_a_warning(tmp_path) -> None:
    body = "time,force,acc\n0,1,2\n0.001,1,2\n0.003,1,2\n"
    parsed = parse_file(_write(tmp_path, "a.csv", body), filename="a.csv", kind="hammer")
    assert parsed.measurement.sample_rate is None
    assert any("not uniform" in w for w in parsed.warnings)


def test_nan_allowed_in_optional_columns(tmp_path) -> None:
    body = "mode,frequency [Hz],damping [%]\n1,48.4,2\n2,147.5,\n"
    parsed = parse_file(_write(tmp_path, "a.csv", body), filename="a.csv", kind="modal_table")
    d = parsed.measurement["damping"]
    assert d[0] == pytest.approx(0.02, rel=UNIT_CONVERSION_RTOL) and np.isnan(d[1])
    assert any("NaN" in w for w in parsed.warnings)


def test_sweep_sine_inputs_outputs_validated(tmp_path) -> None:
    body = "time,shaker,acc1,acc2\n0,1,2,3\n0.001,1,2,3\n"
    path = _write(tmp_path, "a.csv", body)
    parsed = parse_file(path, filename="a.csv", kind="sweep_sine", meta={"inputs": "shaker", "outputs": ["acc1", "acc2"]})
    assert parsed.warnings == []
    with pytest.raises(IngestError, match="meta.outputs names 'acc3'"):
        parse_file(path, filename="a.csv", kind="sweep_sine", meta={"inputs": ["shaker"], "outputs": ["acc3"]})


def test_unknown_kind_lists_kinds(tmp_path) -> None:
    with pytest.raises(IngestError) as info:
        parse_file(_write(tmp_path, "a.csv", "time\n0\n"), filename="a.csv", kind="nope")
    assert info.value.status == 422 and all(k in info.value.detail for k in KINDS)


def test_export_round_trip_is_exact(tmp_path) -> None:
    rng = np.random.default_rng(7)
    n = 257
    source = Measurement.from_arrays(
        {"time": np.arange(n) / 2048.0, "axis": np.where(np.arange(n) < 100, 1.0, 2.0),
         "acceleration": rng.standard_normal(n), "velocity": rng.standard_normal(n) * 1e-3, "force": rng.standard_normal(n) * 1e3},
        units={"time": "s", "acceleration": "m/s^2", "velocity": "m/s", "force": "N"},
    )
    data = measurement_to_csv(source)
    assert data.splitlines()[0] == b"time [s],axis,acceleration [m/s^2],velocity [m/s],force [N]"
    back = parse_file(_write(tmp_path, "x.csv", data), filename="x.csv", kind="accel_run").measurement
    assert back.names == source.names
    for c in source.channels:
        np.testing.assert_array_equal(back[c.name], c.values)
        assert back.channel(c.name).unit == c.unit
    assert back.sample_rate == pytest.approx(2048.0, rel=ROUND_OFF_RTOL)


def test_review_cases_read_right(tmp_path):
    """Files that were once misread: sample rate lost to 6-digit printing, numbered names taken
    for units, a decimal comma missed when the first row has none or the separator is a tab."""
    import io as _io

    from ddfs.ingest import parse_file

    t = np.arange(100_000) / 51_200.0
    buf = _io.StringIO()
    buf.write("time,a\n")
    np.savetxt(buf, np.column_stack([t, np.sin(t)]), delimiter=",", fmt="%.6g")
    p = tmp_path / "six.csv"
    p.write_text(buf.getvalue())
    # the rate from the span of stamps printed to 6 digits: half a unit of the 6th (5e-6 s) at each end, over the span
    stamp_rtol = 2 * 0.5e-5 / t[-1]
    assert parse_file(p, filename=p.name, kind="sweep_sine", meta={}).measurement.sample_rate == pytest.approx(51_200.0, rel=stamp_rtol)
    p = tmp_path / "numbered.csv"
    p.write_text("time,acc(1),acc(2)\n0,1,2\n1,2,3\n")
    assert parse_file(p, filename=p.name, kind="sweep_sine", meta={}).measurement.names == ["time", "acc(1)", "acc(2)"]
    for body in ("time;a\n0;1\n0,1;2,5\n", "time\ta\n0\t1,5\n0,1\t2,5\n"):
        p = tmp_path / "dc.csv"
        p.write_text(body)
        m = parse_file(p, filename=p.name, kind="sweep_sine", meta={}).measurement
        assert m["time"].tolist() == [0.0, 0.1] and m["a"][1] == 2.5
