"""UFF files read as pyuff reads them: a time record of complex values, Latin-1 header text
repaired field by field in its own record, and the records beside the 58s named. Files are
written with pyuff's writer (the Latin-1 bytes put in afterwards, as commercial exporters write
them)."""

from __future__ import annotations

import numpy as np
import pyuff
import pytest

from ddfs.ingest import parse_file
from tests.ingest.writers import _UFF58_COMMON, uff58_time_record, write_uff
from tests.tolerances import ROUND_OFF_RTOL


def _complex_time_record(values: np.ndarray, dt: float) -> dict:
    return pyuff.prepare_58(
        binary=0, id1="analytic signal", id2="NONE", id3="NONE", id4="NONE", id5="NONE", func_type=1, rsp_ent_name="acc",
        rsp_node=3, rsp_dir=3, ref_ent_name="NONE", ref_node=0, ref_dir=0, ord_data_type=6, num_pts=len(values),
        abscissa_spacing=1, abscissa_min=0.0, abscissa_inc=dt, abscissa_spec_data_type=17, abscissa_axis_units_lab="s",
        ordinate_spec_data_type=12, ordinate_axis_units_lab="m/s^2", data=values, x=np.arange(len(values)) * dt,
        **_UFF58_COMMON)


def test_a_complex_time_record_is_stored_as_two_channels_with_a_warning(tmp_path) -> None:
    path = tmp_path / "complex_time.uff"
    z = np.exp(2j * np.pi * 5 * np.arange(200) / 1000.0) * (1 + 0.1 * np.arange(200))
    write_uff(path, [_complex_time_record(z, 1e-3)])
    theirs = pyuff.UFF(str(path)).read_sets(0)["data"]
    parsed = parse_file(path, filename=path.name, kind="sweep_sine")
    m = parsed.measurement
    np.testing.assert_array_equal(m["acc_re"], theirs.real)
    np.testing.assert_array_equal(m["acc_im"], theirs.imag)
    assert m.sample_rate == pytest.approx(1000.0, rel=ROUND_OFF_RTOL)
    assert any("complex values" in w and "acc_re and acc_im" in w for w in parsed.warnings)


def test_latin1_header_text_is_repaired_in_each_records_own_header(tmp_path) -> None:
    path = tmp_path / "lager.uff"
    t = np.arange(64) * 1e-3
    write_uff(path, [uff58_time_record("Lager A", 1, 3, np.sin(t), 1e-3, "m/s^2", binary=False),
                     uff58_time_record("Lager O", 2, 3, np.cos(t), 1e-3, "m/s^2", binary=False)])
    data = path.read_bytes()
    # exporters on Windows write the names in Latin-1: one byte each for Ä and Ö
    data = data.replace(b"Lager A", b"Lager \xc4").replace(b"Lager O", b"Lager \xd6")
    path.write_bytes(data)
    parsed = parse_file(path, filename=path.name, kind="sweep_sine")
    assert parsed.measurement.names == ["time", "Lager Ä", "Lager Ö"]
    np.testing.assert_array_equal(parsed.measurement["Lager Ö"], pyuff.UFF(str(path)).read_sets(1)["data"])


def test_records_beside_the_58s_are_named_in_the_warnings(tmp_path) -> None:
    path = tmp_path / "mixed.uff"
    nodes = pyuff.prepare_15(node_nums=[1, 2, 3], def_cs=[0, 0, 0], disp_cs=[0, 0, 0], color=[1, 1, 1],
                             x=[0.0, 1.0, 2.0], y=[0.0, 0.0, 0.0], z=[0.0, 0.0, 0.0])
    lines = pyuff.prepare_82(trace_num=1, n_nodes=3, color=1, id="beam", nodes=np.array([1, 2, 3]))
    t = np.arange(32) * 1e-3
    write_uff(path, [nodes, lines, uff58_time_record("acc", 1, 3, np.sin(t), 1e-3, "m/s^2", binary=False)])
    parsed = parse_file(path, filename=path.name, kind="sweep_sine")
    note = next(w for w in parsed.warnings if "dataset type(s)" in w)
    assert "15 (nodes)" in note and "82 (trace lines)" in note and "only its dataset 58 records" in note
    np.testing.assert_array_equal(parsed.measurement["acc"], pyuff.UFF(str(path)).read_sets(2)["data"])
