"""The export writers on their own: what the peers' readers (pyuff, scipy.io, h5py, pyarrow)
and DDFS Lab's own importer make of their files, and what they refuse."""

from __future__ import annotations

import contextlib
import io
import json

import h5py
import numpy as np
import pyarrow.parquet as pq
import pytest
import scipy.io

from ddfs.export import columnar, mat, uff
from ddfs.export.dofs import Dof, dof_hints, locate
from ddfs.ingest import parse_file
from tests.tolerances import ROUND_OFF_RTOL, UFF55_RTOL


def _pyuff(content: bytes, tmp_path) -> list[dict]:
    import pyuff

    path = tmp_path / "x.uff"
    path.write_bytes(content)
    with contextlib.redirect_stdout(io.StringIO()):
        return list(pyuff.UFF(str(path)).read_sets())


@pytest.mark.parametrize("name, dof", [
    ("acc_c3_z", Dof(3, 3)), ("c2.x", Dof(2, 1)), ("c4", Dof(4, 2)), ("force_y2", Dof(6, 2)), ("y1", Dof(5, 2)),
    ("12-Y", Dof(12, -2)), ("7+RZ", Dof(7, 6)), ("temperature", Dof(0, 0)),
])
def test_channel_locations_from_names(name, dof):
    assert locate(name) == dof


def test_channel_locations_from_metadata_override_names():
    meta = {"dofs": {"a1": "c2.z", "acc_c1_y": "3-X"}, "hit": "c4.y",
            "uff": {"records": [{"channel": "10+Z/1+Y", "rsp_node": 10, "rsp_dir": 3, "ref_node": 1, "ref_dir": 2}]}}
    hints = dof_hints(meta)
    assert locate("a1", hints) == Dof(2, 3) and locate("acc_c1_y", hints) == Dof(3, -1) and locate("force", hints) == Dof(4, 2)
    assert hints["10+Z/1+Y"] == Dof(10, 3) and hints["10+Z/1+Y/ref"] == Dof(1, 2)
    assert Dof(3, -1).label == "3-X" and Dof(0, 0).label == ""


def test_uff58_refuses_what_it_cannot_hold():
    f = np.linspace(0, 10, 11)
    good = uff.FrfRecord("a__b", np.ones(11, complex), "m/N", "a", "b", Dof(1, 2), Dof(1, 2))
    with pytest.raises(uff.UffError, match="not finite at 1 line"):
        uff.frf_uff58(f, [uff.FrfRecord("a__b", np.where(f == 3, np.nan, 1.0) + 0j, "m/N", "a", "b", Dof(1, 2), Dof(1, 2))])
    with pytest.raises(uff.UffError, match="evenly spaced"):
        uff.frf_uff58(f ** 2, [good])
    with pytest.raises(uff.UffError, match="no FRF"):
        uff.frf_uff58(f, [])


def test_uff55_complex_and_normal_modes_read_back(tmp_path):
    geometry = {1: (-0.4, -0.2, 0.0), 2: (0.4, -0.2, 0.0), 3: (0.4, 0.2, 0.0), 4: (-0.4, 0.2, 0.0)}
    modes = [uff.ModeRecord(1, 48.123456, 0.021, {(1, 2): 1 + 0.02j, (3, -3): 0.5 - 0.1j}),
             uff.ModeRecord(2, 211.5, 0.004, {(2, 1): -0.25 + 0j})]
    sets = _pyuff(uff.modes_uff(modes, geometry=geometry, complex_shapes=True), tmp_path)
    assert [s["type"] for s in sets] == [164, 15, 82, 55, 55]
    first = sets[3]
    assert list(first["node_nums"]) == [1, 2, 3]  # the nodes a shape has values at (the outline's 4th: none)
    assert first["r2"][0] == pytest.approx(1 + 0.02j, rel=UFF55_RTOL) and first["r3"][2] == pytest.approx(-0.5 + 0.1j, rel=UFF55_RTOL)
    w = abs(first["eig"])
    assert w / (2 * np.pi) == pytest.approx(48.123456, rel=UFF55_RTOL) and -first["eig"].real / w == pytest.approx(0.021, rel=UFF55_RTOL)
    normal = _pyuff(uff.modes_uff(modes, geometry=None, complex_shapes=False), tmp_path)
    assert [s["type"] for s in normal] == [164, 55, 55]  # without geometry: the modes alone
    assert normal[1]["freq"] == pytest.approx(48.123456, rel=UFF55_RTOL) and normal[1]["modal_damp_vis"] == pytest.approx(0.021, rel=ROUND_OFF_RTOL)
    with pytest.raises(uff.UffError, match="known node"):
        uff.modes_uff([uff.ModeRecord(1, 10.0, 0.01, {(0, 0): 1.0})], geometry=None, complex_shapes=False)


def _columns():
    rng = np.random.default_rng(4)
    return ({"frequency": np.arange(50.0), "h__f_re": rng.normal(size=50), "h__f_im": rng.normal(size=50), "2:odd name": rng.normal(size=50)},
            {"frequency": "Hz", "h__f_re": "m/N", "h__f_im": "m/N", "2:odd name": "V"})


def test_mat_v5_and_v73_come_back_through_the_importer(tmp_path):
    columns, units = _columns()
    v5 = tmp_path / "v5.mat"
    with v5.open("wb") as out:
        assert mat.write_channels_mat(out, columns, units, info={"dataset_id": 1}) == "5"
    v73 = tmp_path / "v73.mat"
    assert mat.write_channels_mat(v73, columns, units, info={"dataset_id": 1}, version="7.3") == "7.3"
    for path, fmt in ((v5, "mat5"), (v73, "mat73")):
        parsed = parse_file(path, filename=path.name, kind="frf", meta={})
        assert parsed.format == fmt
        got = {c.name: c for c in parsed.measurement.channels}
        for name in ("frequency", "h__f_re", "h__f_im"):
            np.testing.assert_array_equal(got[name].values, columns[name])
            assert got[name].unit == units[name]
        np.testing.assert_array_equal(got["x2_odd_name"].values, columns["2:odd name"])
    names = scipy.io.loadmat(v5, squeeze_me=True)["names"]
    assert str(names["x2_odd_name"]) == "2:odd name"  # the struct names maps a rewritten variable to its channel
    with h5py.File(v73, "r") as f:
        assert f["h__f"].dtype.names == ("real", "imag") and f.userblock_size == 512


def test_mat_version_auto_goes_to_v73_only_for_a_variable_of_2_gib():
    small = {"x": np.zeros(10)}
    assert mat.choose_version(small, "auto") == "5"
    big = {"x": np.lib.stride_tricks.as_strided(np.zeros(1), shape=(mat.V5_MAX_VARIABLE_BYTES // 8,), strides=(0,))}
    assert mat.choose_version(big, "auto") == "7.3"
    with pytest.raises(ValueError, match="version"):
        mat.choose_version(small, "6")  # type: ignore[arg-type]


def test_result_mat_values_and_units():
    schema = {"$defs": {"Mode": {"type": "object", "properties": {"f": {"type": "number", "unit": "Hz"}, "name": {"type": "string"}}}},
              "type": "object", "properties": {"modes": {"type": "array", "items": {"$ref": "#/$defs/Mode"}},
                                               "tau": {"anyOf": [{"type": "number"}, {"type": "null"}], "unit": "s"},
                                               "mac": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}, "unit": ""}}}
    units = mat.schema_units(schema)
    assert units == {"modes": {"f": "Hz"}, "tau": "s", "mac": ""}
    out = io.BytesIO()
    mat.write_result_mat(out, {"modes": [{"f": 1.5, "name": "a"}, {"f": 2.5, "name": "b"}], "tau": None, "mac": [[1, 0.2], [0.2, 1]],
                               "shape": {"1:acc": [0.5, -0.1]}}, units=units, info={"job_id": 3})
    m = scipy.io.loadmat(io.BytesIO(out.getvalue()), squeeze_me=True, struct_as_record=False)
    assert [x.f for x in m["result"].modes] == [1.5, 2.5] and m["result"].tau.size == 0
    np.testing.assert_array_equal(m["result"].mac, [[1, 0.2], [0.2, 1]])
    assert list(m["result"].shape.x1_acc) == [0.5, -0.1]
    assert m["units"].modes.f == "Hz" and json.loads(m["ddfs"]) == {"job_id": 3}


def test_parquet_in_row_groups_pads_a_short_channel_with_nulls():
    table = columnar.channels_table({"t": np.arange(10.0), "short": np.arange(4.0)}, {"t": "s"}, metadata={"dataset_id": 9})
    pieces = list(columnar.chunks(table, "parquet", row_group_rows=3))
    assert len(pieces) >= 4  # a piece per row group, then the footer
    back = pq.read_table(io.BytesIO(b"".join(pieces)))
    assert back.num_rows == 10 and pq.ParquetFile(io.BytesIO(b"".join(pieces))).num_row_groups == 4
    assert back["short"].to_pylist() == [0.0, 1.0, 2.0, 3.0] + [None] * 6
    assert columnar.units_of(back.schema) == {"t": "s", "short": ""} and json.loads(back.schema.metadata[b"ddfs"]) == {"dataset_id": 9}


def _h5_value(f, node):
    """A v7.3 value read with h5py alone, as MATLAB's layout stores it (for the test's checks)."""
    cls = node.attrs["MATLAB_class"].decode()
    if cls == "struct":
        return {k: _h5_value(f, node[k]) for k in node.keys()}
    if cls == "cell":
        refs = node[()]
        return [_h5_value(f, f[refs[k, 0]]) for k in range(refs.shape[0])]
    if node.attrs.get("MATLAB_empty", 0):
        return None
    if cls == "char":
        return node[()].ravel().astype("<u2").tobytes().decode("utf-16-le")
    if cls == "logical":
        return bool(node[()].ravel()[0])
    return node[()].T  # MATLAB is column-major


def test_result_mat_v73_holds_what_v5_holds(tmp_path):
    result = {"modes": [{"f": 1.5, "name": "a"}, {"f": 2.5, "name": "bé"}], "tau": None, "ok": True, "mac": [[1, 0.2], [0.3, 1]],
              "shape": {"1:acc": [0.5, -0.1]}, "count": 3, "notes": ["one", 2.0]}
    units = {"modes": {"f": "Hz"}, "tau": "s"}
    path = tmp_path / "r73.mat"
    assert mat.write_result_mat(path, result, units=units, info={"job_id": 3}, version="7.3") == "7.3"
    assert path.read_bytes()[:19] == b"MATLAB 7.3 MAT-file"
    with h5py.File(path, "r") as f:
        assert f.userblock_size == 512
        got = _h5_value(f, f["result"])
        assert [m["f"][0, 0] for m in got["modes"]] == [1.5, 2.5] and [m["name"] for m in got["modes"]] == ["a", "bé"]
        np.testing.assert_array_equal(got["mac"], [[1, 0.2], [0.3, 1]])  # the row and column order of the JSON
        np.testing.assert_array_equal(got["shape"]["x1_acc"], [[0.5, -0.1]])
        assert got["tau"] is None and got["ok"] is True and got["count"][0, 0] == 3.0
        assert got["notes"][0] == "one" and got["notes"][1][0, 0] == 2.0
        assert _h5_value(f, f["units"]) == {"modes": {"f": "Hz"}, "tau": "s"}
        assert json.loads(_h5_value(f, f["ddfs"])) == {"job_id": 3}
    v5 = io.BytesIO()
    assert mat.write_result_mat(v5, result, units=units, info={"job_id": 3}) == "5"  # auto: v5, where it fits
    m = scipy.io.loadmat(io.BytesIO(v5.getvalue()), squeeze_me=True, struct_as_record=False)
    assert [x.f for x in m["result"].modes] == [1.5, 2.5]
    np.testing.assert_array_equal(m["result"].mac, [[1, 0.2], [0.3, 1]])


def test_result_mat_version_auto_goes_to_v73_only_for_a_result_of_2_gib():
    big = np.lib.stride_tricks.as_strided(np.zeros(1), shape=(1, mat.V5_MAX_VARIABLE_BYTES // 16), strides=(0, 0))
    small = mat.matlab_value({"x": [1.0, 2.0], "name": "a"})
    assert mat.result_version(small, "auto") == "5"
    assert mat.result_version({"a": {"x": big}, "b": {"y": big}}, "auto") == "7.3"  # two halves: one struct over the limit
    assert mat.result_version({"a": big}, "auto") == "5"
    assert mat.result_version(small, "7.3") == "7.3"
    with pytest.raises(ValueError, match="version"):
        mat.result_version(small, "6")  # type: ignore[arg-type]
