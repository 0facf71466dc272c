"""Requests that once produced a 500: each now gets a 4xx naming the problem, nothing stored."""

import json

import pytest

from tests.api.helpers import store_counts, sweep_csv, upload

META = json.dumps({"inputs": ["u1"], "outputs": ["y1"]})


def test_empty_file(client, session):
    r = upload(client, b"", meta=META)
    assert r.status_code == 422 and "empty" in r.json()["detail"]
    assert store_counts(session)["datasets"] == 0


@pytest.mark.parametrize("path", ["/api/v1/rigs/4294967296", "/api/v1/datasets/99999999999", "/api/v1/jobs/2147483648",
                                  "/api/v1/datasets/0", "/datasets/99999999999"])
def test_ids_beyond_the_database_range(client, path):
    assert client.get(path).status_code == 422


def test_rig_id_beyond_range_in_forms_and_bodies(client):
    content, _ = sweep_csv(n=50)
    assert upload(client, content, meta=META, rig_id=str(2**40)).status_code == 422
    assert client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": 2**40}).status_code == 422
    assert client.post("/api/v1/jobs", json={"kind": "modal_analysis", "dataset_ids": [2**40]}).status_code == 422


def test_nan_in_job_params(client):
    rig = client.post("/api/v1/rigs/presets/paper").json()
    body = '{"kind": "modal_analysis", "rig_id": %d, "params": {"Z_g": NaN}}' % rig["id"]
    r = client.post("/api/v1/jobs", content=body, headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and "Z_g" in r.json()["detail"]


def test_huge_integer_in_meta(client, session):
    content, _ = sweep_csv(n=50)
    r = upload(client, content, meta='{"inputs": ["u1"], "Z_g": 1' + "0" * 400 + "}")
    assert r.status_code == 422 and "Z_g" in r.json()["detail"]
    ds = upload(client, content, meta=META).json()
    r = client.patch(f"/api/v1/datasets/{ds['id']}", content='{"meta": {"X_g": 1' + "0" * 400 + "}}", headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and "X_g" in r.json()["detail"]


def test_long_names_are_refused_before_the_database(client, session):
    content, _ = sweep_csv(n=50)
    r = client.post("/api/v1/datasets", data={"kind": "sweep_sine", "meta": META}, files={"file": ("x" * 600 + ".csv", content)})
    assert r.status_code == 422 and "file name" in r.json()["detail"]
    long_col = b"time," + b"c" * 250 + b"\n0,1\n1,2\n"
    r = client.post("/api/v1/datasets", data={"kind": "sweep_sine"}, files={"file": ("a.csv", long_col)})
    assert r.status_code == 422 and "channel name" in r.json()["detail"]
    assert store_counts(session)["datasets"] == 0


def test_download_of_a_file_with_a_non_latin_name(client):
    content, _ = sweep_csv(n=50)
    ds = client.post("/api/v1/datasets", data={"kind": "sweep_sine", "meta": META}, files={"file": ("测试—run.csv", content)}).json()
    r = client.get(f"/api/v1/datasets/{ds['id']}/file")
    assert r.status_code == 200 and r.content == content
    assert "filename*=UTF-8''" in r.headers["content-disposition"]
    assert client.get(f"/api/v1/datasets/{ds['id']}/csv").status_code == 200


def test_model_update_targets_are_checked_at_submission(client):
    rig = client.post("/api/v1/rigs/presets/paper").json()
    r = client.post("/api/v1/jobs", json={"kind": "model_update", "rig_id": rig["id"], "params": {"targets": [{"Z_g": 0.1}]}})
    assert r.status_code == 422 and "params.targets.0.modes" in {e["field"] for e in r.json()["errors"]}
