"""Exports through the API, read back by the peers' own readers: pyuff (UFF 58/58b, 55, 15,
82), scipy.io.loadmat and h5py (MAT v5 and v7.3), pyarrow (Parquet, Arrow IPC). The data is a
virtual-bench impact test of a known rig, uploaded as a UFF file; its FRF and modes are
computed by the real jobs."""

from __future__ import annotations

import contextlib
import io
import json
import zipfile

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import scipy.io

from ddfs.ingest.writers import write_measurement
from ddfs.services.exports import file_stem as exports_stem
from ddfs.science.dynamics import corner_displacements, default_corners
from ddfs.science.virtual_bench import hammer_test
from ddfs.science.virtual_bench.record import jsonable
from tests.api.helpers import csv_bytes, run_job, upload_ok
from tests.science.dynamics.rigs import rig
from tests.tolerances import UFF55_RTOL, UFF58_ASCII_RTOL

TRUTH = rig()
Z_G, X_G = 0.15, 0.2


def pyuff_sets(content: bytes, tmp_path) -> list[dict]:
    import pyuff

    path = tmp_path / "read.uff"
    path.write_bytes(content)
    with contextlib.redirect_stdout(io.StringIO()):
        sets = pyuff.UFF(str(path)).read_sets()
    return [sets] if isinstance(sets, dict) else list(sets)


@pytest.fixture(scope="module")
def hammer_file(tmp_path_factory):
    rec = hammer_test(TRUTH, np.random.default_rng(29), hit="c1.y", Z_g=Z_G, X_g=X_G, double_hit=False, pulse_duration_s=1.5e-3,
                      n_hits=3)
    path = tmp_path_factory.mktemp("hammer") / f"{rec.name}.uff"
    write_measurement(rec.measurement, path, "uff")
    return path, jsonable(rec.meta)


@pytest.fixture
def campaign(client, db, hammer_file):
    """A rig, its impact record, the FRF estimated from it and the modes extracted from that."""
    path, meta = hammer_file
    rig_id = client.post("/api/v1/rigs", json={"name": "export bench", "parameters": TRUTH.to_dict()}).json()["id"]
    hammer = upload_ok(client, path.read_bytes(), kind="hammer", filename=path.name, rig_id=rig_id, meta=json.dumps(meta))
    frf_job = run_job(client, db[1], "frf_estimate", dataset_ids=[hammer["id"]], params={"block_length_s": 1.0})
    frf_id = frf_job["output_dataset_ids"][0]
    modal = run_job(client, db[1], "modal_extract", dataset_ids=[frf_id], params={"f_min": 20.0, "f_max": 450.0})
    return {"rig_id": rig_id, "hammer": hammer, "frf_job": frf_job, "frf_id": frf_id, "modal": modal}


def _full(client, dataset_id: int) -> dict[str, np.ndarray]:
    r = client.get(f"/api/v1/datasets/{dataset_id}/data", params={"max_points": 0})
    assert r.status_code == 200, r.text
    assert r.headers["X-Decimated"] == "false" and r.json()["decimated"] is False
    return {k: np.array(v, dtype=float) for k, v in r.json()["channels"].items()}


def test_frf_as_uff58_binary_and_ascii(client, campaign, tmp_path):
    channels = _full(client, campaign["frf_id"])
    outputs = campaign["frf_job"]["result"]["outputs"]
    for binary in (True, False):
        r = client.get(f"/api/v1/datasets/{campaign['frf_id']}/uff", params={"binary": binary})
        assert r.status_code == 200, r.text
        assert "attachment" in r.headers["content-disposition"]
        sets = pyuff_sets(r.content, tmp_path)
        assert sets[0]["type"] == 164 and sets[0]["units_code"] == 1  # SI
        records = {s["rsp_ent_name"]: s for s in sets if s["type"] == 58}
        assert set(records) == set(outputs)
        for name in outputs:
            rec = records[name]
            expected = channels[f"{name}__force_re"] + 1j * channels[f"{name}__force_im"]
            if binary:
                np.testing.assert_array_equal(rec["data"], expected)
            else:
                np.testing.assert_allclose(rec["data"], expected, rtol=UFF58_ASCII_RTOL, atol=UFF58_ASCII_RTOL * np.abs(expected).max())
            np.testing.assert_array_equal(rec["x"], channels["frequency"])
            corner, direction = name.split("_")[1], name.split("_")[2]
            assert (rec["rsp_node"], rec["rsp_dir"]) == (int(corner[1]), "xyz".index(direction) + 1)
            assert (rec["ref_node"], rec["ref_dir"]) == (1, 2)  # the hammer's hit, c1.y, from the source run's meta
            assert rec["func_type"] == 4 and rec["ordinate_axis_units_lab"] == "m/s^2/N"
            assert rec["ordinate_spec_data_type"] == 12 and rec["orddenom_spec_data_type"] == 13  # acceleration / force


def test_frf_estimate_job_as_uff58_is_its_dataset(client, campaign, tmp_path):
    by_job = client.get(f"/api/v1/jobs/{campaign['frf_job']['id']}/uff")
    by_dataset = client.get(f"/api/v1/datasets/{campaign['frf_id']}/uff")
    assert by_job.status_code == by_dataset.status_code == 200
    assert [s["data"].tolist() for s in pyuff_sets(by_job.content, tmp_path) if s["type"] == 58] == \
           [s["data"].tolist() for s in pyuff_sets(by_dataset.content, tmp_path) if s["type"] == 58]


def test_modal_extract_modes_as_uff55_with_geometry(client, campaign, tmp_path):
    result = campaign["modal"]["result"]
    r = client.get(f"/api/v1/jobs/{campaign['modal']['id']}/uff")
    assert r.status_code == 200, r.text
    sets = pyuff_sets(r.content, tmp_path)
    assert [s["type"] for s in sets[:3]] == [164, 15, 82]
    nodes = sets[1]
    corners = default_corners(TRUTH)
    for k, name in enumerate(("c1", "c2", "c3", "c4")):
        assert nodes["node_nums"][k] == k + 1
        np.testing.assert_allclose([nodes["x"][k], nodes["y"][k], nodes["z"][k]], corners[name], rtol=UFF55_RTOL)
    assert list(sets[2]["nodes"]) == [1, 2, 3, 4, 1]
    modes = [s for s in sets if s["type"] == 55]
    assert len(modes) == len(result["modes"]) > 0
    for rec, mode in zip(modes, result["modes"]):
        assert rec["analysis_type"] == 3 and rec["mode_n"] == result["modes"].index(mode) + 1
        w = abs(rec["eig"])
        assert w / (2 * np.pi) == pytest.approx(mode["frequency_hz"], rel=UFF55_RTOL)
        assert -rec["eig"].real / w == pytest.approx(mode["damping_ratio"], rel=UFF55_RTOL)
        for channel, (re_, im_) in mode["shape"].items():
            corner, direction = channel.split("__")[0].split("_")[1:]
            row = list(rec["node_nums"]).index(int(corner[1]))
            got = rec[f"r{'xyz'.index(direction) + 1}"][row]
            np.testing.assert_allclose([got.real, got.imag], [re_, im_], rtol=UFF55_RTOL, atol=UFF55_RTOL)


def test_modal_analysis_modes_as_uff55_normal_modes_at_the_corners(client, db, campaign, tmp_path):
    job = run_job(client, db[1], "modal_analysis", rig_id=campaign["rig_id"], params={"Z_g": Z_G, "X_g": X_G})
    r = client.get(f"/api/v1/jobs/{job['id']}/uff")
    assert r.status_code == 200, r.text
    modes = [s for s in pyuff_sets(r.content, tmp_path) if s["type"] == 55]
    result = job["result"]
    assert len(modes) == len(result["modes"])
    for rec, mode in zip(modes, result["modes"]):
        assert rec["analysis_type"] == 2 and rec["freq"] == pytest.approx(mode["frequency_hz"], rel=UFF55_RTOL)
        q = np.array([mode["shape"][d] for d in result["dofs"]])
        at = corner_displacements(TRUTH, q, Z_g=Z_G, X_g=X_G)
        scale = np.abs(q).max()
        for k, name in enumerate(("c1", "c2", "c3", "c4")):
            row = list(rec["node_nums"]).index(k + 1)
            np.testing.assert_allclose([rec["r1"][row], rec["r2"][row], rec["r3"][row]], at[name], rtol=UFF55_RTOL, atol=UFF55_RTOL * scale)
        for node, dof in ((5, "y1"), (6, "y2")):  # the nuts, along y
            row = list(rec["node_nums"]).index(node)
            assert rec["r2"][row] == pytest.approx(mode["shape"][dof], rel=UFF55_RTOL, abs=UFF55_RTOL * scale)


def test_channels_as_mat_v5_and_v73(client, campaign, tmp_path):
    ds = campaign["hammer"]
    channels = _full(client, ds["id"])
    units = {c["name"]: c["unit"] for c in ds["channels"]}
    r = client.get(f"/api/v1/datasets/{ds['id']}/mat")
    assert r.status_code == 200 and r.headers["X-MAT-Version"] == "5"
    m = scipy.io.loadmat(io.BytesIO(r.content), squeeze_me=True)
    for name, values in channels.items():
        np.testing.assert_array_equal(m[name], values)
        assert str(m["units"][name]) == units[name]
    assert m["sample_rate"] == ds["sample_rate"] and json.loads(str(m["ddfs"]))["dataset_id"] == ds["id"]

    r = client.get(f"/api/v1/datasets/{ds['id']}/mat", params={"version": "7.3"})
    assert r.status_code == 200 and r.headers["X-MAT-Version"] == "7.3" and r.content[:19] == b"MATLAB 7.3 MAT-file"
    path = tmp_path / "v73.mat"
    path.write_bytes(r.content)
    with h5py.File(path, "r") as f:
        for name, values in channels.items():
            assert f[name].attrs["MATLAB_class"] == b"double"
            np.testing.assert_array_equal(f[name][()].T.ravel(), values)
            unit = f["units"][name][()].ravel()
            assert "".join(map(chr, unit)) == units[name]


def test_frf_as_mat_holds_complex_vectors(client, campaign):
    channels = _full(client, campaign["frf_id"])
    m = scipy.io.loadmat(io.BytesIO(client.get(f"/api/v1/datasets/{campaign['frf_id']}/mat").content), squeeze_me=True)
    name = f"{campaign['frf_job']['result']['outputs'][0]}__force"
    np.testing.assert_array_equal(m[name], channels[f"{name}_re"] + 1j * channels[f"{name}_im"])
    assert str(m["units"][name]) == "m/s^2/N"


def test_result_as_mat_with_units(client, campaign, tmp_path):
    r = client.get(f"/api/v1/jobs/{campaign['modal']['id']}/mat")
    assert r.status_code == 200, r.text
    m = scipy.io.loadmat(io.BytesIO(r.content), squeeze_me=True, struct_as_record=False)
    modes = np.atleast_1d(m["result"].modes)
    result = campaign["modal"]["result"]
    assert [mode.frequency_hz for mode in modes] == [mode["frequency_hz"] for mode in result["modes"]]
    assert m["units"].modes.frequency_hz == "Hz" and m["units"].window_tau_s == "s"
    assert json.loads(m["ddfs"])["job_id"] == campaign["modal"]["id"]
    assert r.headers["X-MAT-Version"] == "5"  # auto: v5, where it fits

    r = client.get(f"/api/v1/jobs/{campaign['modal']['id']}/mat", params={"version": "7.3"})
    assert r.status_code == 200 and r.headers["X-MAT-Version"] == "7.3" and r.content[:19] == b"MATLAB 7.3 MAT-file"
    path = tmp_path / "result73.mat"
    path.write_bytes(r.content)
    with h5py.File(path, "r") as f:
        modes = f["result"]["modes"]
        assert modes.attrs["MATLAB_class"] == b"cell"
        assert [f[ref]["frequency_hz"][0, 0] for ref in modes[:, 0]] == [mode["frequency_hz"] for mode in result["modes"]]
        unit = f["units"]["modes"]["frequency_hz"][()].ravel()
        assert "".join(map(chr, unit)) == "Hz"
    assert client.get(f"/api/v1/jobs/{campaign['modal']['id']}/mat", params={"version": "6"}).status_code == 422


@pytest.mark.parametrize("fmt", ["parquet", "arrow"])
def test_channels_as_parquet_and_arrow_with_units(client, campaign, fmt):
    ds = campaign["hammer"]
    channels = _full(client, ds["id"])
    r = client.get(f"/api/v1/datasets/{ds['id']}/{fmt}")
    assert r.status_code == 200, r.text
    table = pq.read_table(io.BytesIO(r.content)) if fmt == "parquet" else pa.ipc.open_stream(r.content).read_all()
    assert table.column_names == list(channels)
    for name, values in channels.items():
        np.testing.assert_array_equal(table[name].to_numpy(), values)
        assert table.schema.field(name).metadata[b"unit"].decode() == next(c["unit"] for c in ds["channels"] if c["name"] == name)
    info = json.loads(table.schema.metadata[b"ddfs"])
    assert info["dataset_id"] == ds["id"] and info["meta"]["hit"] == "c1.y" and info["sample_rate"] == ds["sample_rate"]


def test_result_tables_as_csv_parquet_and_arrow(client, campaign):
    job_id = campaign["modal"]["id"]
    tables = client.get(f"/api/v1/jobs/{job_id}/figures").json()["tables"]
    assert tables
    table = tables[0]
    csv = client.get(f"/api/v1/jobs/{job_id}/tables/{table['id']}.csv")
    assert csv.status_code == 200 and csv.headers["content-type"].startswith("text/csv")
    assert csv.text.splitlines()[0].count(",") == len(table["columns"]) - 1
    parquet = pq.read_table(io.BytesIO(client.get(f"/api/v1/jobs/{job_id}/tables/{table['id']}.parquet").content))
    arrow = pa.ipc.open_stream(client.get(f"/api/v1/jobs/{job_id}/tables/{table['id']}.arrow").content).read_all()
    assert parquet.equals(arrow)
    assert parquet.column_names == [c["key"] for c in table["columns"]] and parquet.num_rows == len(table["rows"])
    for column in table["columns"]:
        meta = parquet.schema.field(column["key"]).metadata
        assert meta[b"label"].decode() == column["label"]
        if column.get("unit") is not None:
            assert meta[b"unit"].decode() == column["unit"]


def test_data_full_resolution_and_the_decimation_header(client, campaign):
    frf = client.get(f"/api/v1/datasets/{campaign['frf_id']}").json()
    channels = _full(client, frf["id"])
    assert {len(v) for v in channels.values()} == {frf["n_samples"]}
    r = client.get(f"/api/v1/datasets/{frf['id']}/data", params={"max_points": 100})
    assert r.json()["decimated"] is True and r.headers["X-Decimated"] == "true; max_points=100"


def test_bad_export_requests_are_clear_4xx(client, campaign):
    hammer, frf = campaign["hammer"]["id"], campaign["frf_id"]
    cases = {
        "/api/v1/datasets/999999/uff": 404,
        "/api/v1/datasets/999999/parquet": 404,
        "/api/v1/datasets/999999/mat": 404,
        f"/api/v1/datasets/{hammer}/uff": 422,  # a time record, not an FRF
        f"/api/v1/datasets/{frf}/mat?version=6": 422,
        "/api/v1/jobs/999999/uff": 404,
        "/api/v1/jobs/999999/mat": 404,
        f"/api/v1/jobs/{campaign['modal']['id']}/tables/nope.csv": 404,
        f"/api/v1/jobs/{campaign['modal']['id']}/tables/modes.xlsx": 422,
        f"/api/v1/datasets/{hammer}/data?max_points=2": 422,
    }
    for url, status in cases.items():
        r = client.get(url)
        assert r.status_code == status, (url, r.status_code, r.text)
        assert r.headers["content-type"].startswith("application/problem+json") and r.json()["detail"], url
    assert "kind frf" in client.get(f"/api/v1/datasets/{hammer}/uff").json()["detail"]


def test_a_job_that_has_no_uff_form_or_has_not_succeeded(client, db):
    ds = upload_ok(client, csv_bytes({"axis": np.ones(20), "velocity": np.linspace(0.01, 0.2, 20), "force": np.linspace(30, 60, 20)}),
                   kind="friction")
    job = run_job(client, db[1], "friction_fit", dataset_ids=[ds["id"]])
    r = client.get(f"/api/v1/jobs/{job['id']}/uff")
    assert r.status_code == 422 and "friction_fit" in r.json()["detail"]
    assert client.get(f"/api/v1/jobs/{job['id']}/mat").status_code == 200  # any result goes out as MAT
    queued = client.post("/api/v1/jobs", json={"kind": "friction_fit", "dataset_ids": [ds["id"]], "params": {"noise": "proportional"}}).json()
    r = client.get(f"/api/v1/jobs/{queued['id']}/mat")
    assert r.status_code == 409 and "queued" in r.json()["detail"]


def test_long_channel_as_parquet_and_the_full_resolution_limit(client, monkeypatch):
    from ddfs.services import channel_data

    n = 100_000
    t = np.arange(n) / 1e4
    x = np.sin(t * 7.0)
    ds = upload_ok(client, csv_bytes({"time": t, "u": x, "y": -x}), kind="sweep_sine", meta=json.dumps({"inputs": ["u"], "outputs": ["y"]}))
    table = pq.read_table(io.BytesIO(client.get(f"/api/v1/datasets/{ds['id']}/parquet").content))
    assert table.num_rows == n and len(table.to_batches()) >= 1
    np.testing.assert_array_equal(table["u"].to_numpy(), np.array(_full(client, ds["id"])["u"]))
    # a JSON answer of every sample is bounded; the error names the route that has no bound
    monkeypatch.setattr(channel_data, "FULL_RESOLUTION_LIMIT", n)
    r = client.get(f"/api/v1/datasets/{ds['id']}/data", params={"max_points": 0, "channels": ["u", "y"]})
    assert r.status_code == 422 and f"/api/v1/datasets/{ds['id']}/parquet" in r.json()["detail"]
    assert client.get(f"/api/v1/datasets/{ds['id']}/data", params={"max_points": 0, "channels": "u"}).status_code == 200


def test_campaign_zip_holds_originals_uff_tables_and_a_manifest(client, db, campaign, hammer_file, tmp_path):
    analysis = run_job(client, db[1], "modal_analysis", rig_id=campaign["rig_id"], params={"Z_g": Z_G, "X_g": X_G})
    r = client.get(f"/api/v1/rigs/{campaign['rig_id']}/campaign.zip")
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    path = tmp_path / "campaign.zip"
    path.write_bytes(r.content)
    with zipfile.ZipFile(path) as zf:
        assert zf.testzip() is None
        names = set(zf.namelist())
        manifest = json.loads(zf.read("manifest.json"))
        hammer, frf_id = campaign["hammer"], campaign["frf_id"]
        assert zf.read(f"measured/{hammer['id']}-{hammer_file[0].name}") == hammer_file[0].read_bytes()  # the original, as uploaded
        by_id = {d["id"]: d for d in manifest["datasets"]}
        assert by_id[hammer["id"]]["measured"] and by_id[hammer["id"]]["sha256"] == hammer["sha256"]
        assert not by_id[frf_id]["measured"] and by_id[frf_id]["source_ids"] == [hammer["id"]]
        assert by_id[frf_id]["source_job_id"] == campaign["frf_job"]["id"]
        assert manifest["configurations"] == [{"Z_g": Z_G, "X_g": X_G, "dataset_ids": [hammer["id"], frf_id]}]
        assert [rev["revision"] for rev in manifest["rig"]["revisions"]] == [1] and manifest["rig"]["revisions"][0]["parameters"]["L"] == TRUTH.L
        jobs = {j["job_id"]: j for j in manifest["jobs"]}
        assert set(jobs) == {campaign["frf_job"]["id"], campaign["modal"]["id"], analysis["id"]}
        assert {"job_id": campaign["frf_job"]["id"], "from_datasets": [hammer["id"]], "to_datasets": [frf_id],
                "rig_revision": 1} in manifest["lineage"]
        for listed in [f for d in manifest["datasets"] for f in d["files"]] + [f for j in manifest["jobs"] for f in j["files"]]:
            assert listed in names
        frf_uff = next(f for f in by_id[frf_id]["files"] if f.startswith("frf/"))
        sets = pyuff_sets(zf.read(frf_uff), tmp_path)
        assert sum(s["type"] == 58 for s in sets) == len(campaign["frf_job"]["result"]["outputs"])
        for job in (campaign["modal"], analysis):
            modes_file = next(f for f in jobs[job["id"]]["files"] if f.startswith("modes/"))
            sets = pyuff_sets(zf.read(modes_file), tmp_path)
            assert [s["type"] for s in sets[:3]] == [164, 15, 82] and sum(s["type"] == 55 for s in sets) == len(job["result"]["modes"])
        derived = pq.read_table(io.BytesIO(zf.read(f"derived/{frf_id}-{exports_stem(by_id[frf_id]['name'])}.parquet")))
        assert derived.num_rows == by_id[frf_id]["n_samples"]
        table_files = [f for f in jobs[campaign["modal"]["id"]]["files"] if f.startswith("tables/")]
        assert table_files and {f.rsplit(".", 1)[1] for f in table_files} == {"csv", "parquet"}
        parquet = pq.read_table(io.BytesIO(zf.read(next(f for f in table_files if f.endswith(".parquet")))))
        csv_rows = zf.read(next(f for f in table_files if f.endswith(".csv"))).decode().splitlines()
        assert len(csv_rows) == parquet.num_rows + 1
        assert manifest["skipped"] == []
    assert client.get("/api/v1/rigs/999999/campaign.zip").status_code == 404
