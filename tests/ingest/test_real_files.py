"""The public real files in tests/data/real/ import as their README describes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from ddfs.ingest import IngestError, parse_file
from tests.real_data import real_file
from tests.tolerances import ROUND_OFF_RTOL, UFF_ASCII_VS_BINARY_RTOL, UNIT_CONVERSION_RTOL



def _parse(rel: str, kind: str, meta: dict | None = None):
    path = real_file(rel)
    return parse_file(path, filename=path.name, kind=kind, meta=meta)


def test_sample_uff58_ascii_and_binary_give_the_same_record() -> None:
    a = _parse("uff/Sample_UFF58_ascii.uff", "sweep_sine")
    b = _parse("uff/Sample_UFF58b_bin.uff", "sweep_sine")
    assert (a.format, b.format) == ("uff58", "uff58b")
    for parsed in (a, b):
        m = parsed.measurement
        assert m.names == ["time", "Mic 01"] and m.channel("Mic 01").unit == "Pa"
        assert m.channel("Mic 01").length == 79_292
        assert parsed.meta["sample_interval"] == pytest.approx(1.52588e-5, rel=ROUND_OFF_RTOL)
    np.testing.assert_array_equal(a.measurement["time"], b.measurement["time"])
    np.testing.assert_allclose(a.measurement["Mic 01"], b.measurement["Mic 01"], rtol=UFF_ASCII_VS_BINARY_RTOL, atol=0)


def test_mpstd_binary58b_with_malformed_header() -> None:
    parsed = _parse("uff/mpstd-set001-binary58b.uff", "sweep_sine", {"inputs": [], "outputs": ["1+Z", "2+Z", "3+Z"]})
    m = parsed.measurement
    assert parsed.format == "uff58b"
    assert m.names == ["time", "1+Z", "2+Z", "3+Z", "1+Z#2"]
    assert all(m.channel(n).unit == "m/s^2" and m.channel(n).length == 222_400 for n in m.names[1:])
    assert m.sample_rate == pytest.approx(1.0 / 3.125e-4, rel=ROUND_OFF_RTOL)
    assert any("repeats DOF '1+Z'" in w for w in parsed.warnings)
    assert all(np.isfinite(m[n]).all() and np.abs(m[n]).max() < 10.0 for n in m.names[1:])


def test_psd_is_refused_naming_its_function_type() -> None:
    with pytest.raises(IngestError) as info:
        _parse("uff/sample_dataset58_psd.uff", "frf")
    assert info.value.status == 422 and "function type 9 (power spectral density)" in info.value.detail


def test_non_ascii_header_frf_imports() -> None:
    parsed = _parse("uff/non_ascii_header.uff", "frf")
    m = parsed.measurement
    assert m.channel("frequency").length == 6 and len(m.complex_names()) == 1
    np.testing.assert_allclose(np.diff(m["frequency"]), 0.195313, rtol=ROUND_OFF_RTOL)
    # Its header is Latin-1 (byte 0xB2 is "²"): the unit reads as written, not as "m/s\ufffd".
    name = m.complex_names()[0]
    assert m.channel(f"{name}_re").unit == "(1/N)*(m/s²)"
    assert parsed.meta["uff"]["records"][0]["ordinate_unit"] == "(1/N)*(m/s²)"


def test_geometry_only_uff_says_there_is_no_function_data() -> None:
    with pytest.raises(IngestError) as info:
        _parse("uff/artemis-geometry-export.uff", "frf")
    assert info.value.status == 422 and "no dataset 58" in info.value.detail and "15 (nodes), 82 (trace lines), 2412 (elements)" in info.value.detail


def test_friction_test_data_1() -> None:
    parsed = _parse("friction/test_data_1.csv", "friction", {"columns": {"Friction": "force"}, "axis": "y1"})
    m = parsed.measurement
    assert m.channel("force").length == 433
    np.testing.assert_array_equal(m["normal"], 100.0)
    np.testing.assert_array_equal(m["axis"], 1.0)
    raw = pd.read_csv(real_file("friction/test_data_1.csv"))
    np.testing.assert_array_equal(m["velocity"], raw["Velocity"].to_numpy())


def test_friction_test_data_2_units_converted_from_the_header() -> None:
    parsed = _parse("friction/test_data_2.txt", "friction", {"columns": {"Friction": "force"}, "axis": "y2"})
    m = parsed.measurement
    raw = pd.read_csv(real_file("friction/test_data_2.txt"), sep="\t")
    assert m.channel("time").length == 42_579 == len(raw)
    assert (m.channel("position").unit, m.channel("force").unit, m.channel("normal").unit) == ("m", "N", "N")
    np.testing.assert_allclose(m["position"], raw["Position [mm]"].to_numpy() * 1e-3, rtol=UNIT_CONVERSION_RTOL)
    np.testing.assert_allclose(m["force"], raw["Friction [uN]"].to_numpy() * 1e-6, rtol=UNIT_CONVERSION_RTOL)
    assert parsed.meta["original_units"] == {"normal": "uN", "position": "mm", "force": "uN"}
    # The file logs at 200 Hz but has gaps (steps of 0.009 s and 0.01 s): no sample rate is claimed.
    assert m.sample_rate is None and any("not uniform" in w for w in parsed.warnings)


@pytest.mark.parametrize("point", [1, 2, 3])
def test_beam_frf_text_files(point: int) -> None:
    rel = f"beam-frf/meas_point_{point}.txt"
    parsed = _parse(rel, "frf", {"frequency_step": 1.0, "channel": f"H1{point}"})
    m = parsed.measurement
    assert parsed.format == "frf_text"
    np.testing.assert_array_equal(m["frequency"], np.arange(1001.0))
    expected = np.array([complex(line) for line in real_file(rel).read_text().split()])
    np.testing.assert_array_equal(m.complex(f"H1{point}"), expected)
