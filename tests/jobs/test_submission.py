"""Submitting, listing and cancelling jobs through the API (no engine running)."""

import pytest


@pytest.fixture
def rig(client):
    return client.post("/api/v1/rigs/presets/paper").json()


def test_kinds_carry_a_params_schema(client):
    kinds = {k["name"]: k for k in client.get("/api/v1/jobs/kinds").json()}
    ma = kinds["modal_analysis"]
    assert ma["needs_rig"] is True
    assert {"model", "Z_g", "X_g"} <= set(ma["params_schema"]["properties"])
    assert "m" in ma["params_schema"]["properties"]["Z_g"]["description"]


def test_submit_returns_202_queued_with_the_rig_revision(client, rig):
    r = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"], "params": {"Z_g": 0.15}})
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["status"] == "queued" and job["rig_revision"] == 1 and job["params"]["Z_g"] == 0.15
    assert client.get(f"/api/v1/jobs/{job['id']}").json()["status"] == "queued"
    page = client.get("/api/v1/jobs", params={"status": "queued", "kind": "modal_analysis"}).json()
    assert page["total"] == 1 and page["items"][0]["id"] == job["id"]


@pytest.mark.parametrize(
    "body, field",
    [
        ({"kind": "nonsense"}, "kind"),
        ({"kind": "modal_analysis", "params": {"Z_g": "tall"}}, "params.Z_g"),
        ({"kind": "modal_analysis", "params": {"model": "seven_dof"}}, "params.model"),
        ({"kind": "modal_analysis", "params": {"colour": 1}}, "params.colour"),
        ({"kind": "modal_analysis"}, "rig_id"),
        ({"kind": "modal_analysis", "rig_id": 999}, "rig_id"),
    ],
)
def test_bad_submissions_name_the_field(client, rig, body, field):
    if body.get("params", {}).get("Z_g") == "tall" or "model" in body.get("params", {}) or "colour" in body.get("params", {}):
        body = dict(body, rig_id=rig["id"])
    r = client.post("/api/v1/jobs", json=body)
    assert r.status_code == 422, r.text
    assert field in {e["field"] for e in r.json()["errors"]}
    assert client.get("/api/v1/jobs").json()["total"] == 0


def test_dataset_of_the_wrong_kind_is_refused(client, rig):
    ds = client.post("/api/v1/datasets", data={"kind": "friction"}, files={"file": ("f.csv", b"axis,velocity,force\ny1,0.01,40\n")}).json()
    r = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"], "dataset_ids": [ds["id"]]})
    assert r.status_code == 422 and "friction" in r.json()["detail"]


def test_cancel_a_queued_job(client, rig):
    job = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"]}).json()
    r = client.post(f"/api/v1/jobs/{job['id']}/cancel")
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    assert client.post(f"/api/v1/jobs/{job['id']}/cancel").status_code == 409


def test_idempotency_key_on_submit(client, rig):
    h = {"Idempotency-Key": "nightly-7"}
    a = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"]}, headers=h)
    b = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"]}, headers=h)
    assert a.json()["id"] == b.json()["id"] and b.headers["Idempotent-Replayed"] == "true"
    assert client.get("/api/v1/jobs").json()["total"] == 1


def test_events_stream_ends_for_a_finished_job(client, rig):
    job = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"]}).json()
    client.post(f"/api/v1/jobs/{job['id']}/cancel")
    with client.stream("GET", f"/api/v1/jobs/{job['id']}/events") as r:
        text = "".join(r.iter_text())
    assert "event: update" in text and "event: end" in text and '"cancelled"' in text
    assert client.get("/api/v1/jobs/424242/events").status_code == 404


def test_idempotency_key_with_another_body_is_422_naming_the_difference(client, rig):
    h = {"Idempotency-Key": "nightly-8"}
    first = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"], "params": {"Z_g": 0.15}}, headers=h)
    assert first.status_code == 202
    other = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"], "params": {"Z_g": 0.30}}, headers=h)
    assert other.status_code == 422 and other.headers["content-type"].startswith("application/problem+json")
    assert "nightly-8" in other.json()["detail"] and "params.Z_g" in other.json()["detail"]
    assert [e["field"] for e in other.json()["errors"]] == ["params.Z_g"]
    kind = client.post("/api/v1/jobs", json={"kind": "frf_estimate", "dataset_ids": []}, headers=h)
    assert kind.status_code == 422 and "kind" in {e["field"] for e in kind.json()["errors"]}
    # The same request spelled with its defaults is the same request.
    same = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"],
                                             "params": {**first.json()["params"]}}, headers=h)
    assert same.status_code == 202 and same.json()["id"] == first.json()["id"]
    assert client.get("/api/v1/jobs").json()["total"] == 1


def test_a_replay_shows_the_jobs_current_state(client, rig):
    h = {"Idempotency-Key": "nightly-9"}
    job = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"]}, headers=h).json()
    assert job["status"] == "queued"
    client.post(f"/api/v1/jobs/{job['id']}/cancel")
    again = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"]}, headers=h)
    assert again.headers["Idempotent-Replayed"] == "true"
    assert again.json()["id"] == job["id"] and again.json()["status"] == "cancelled"


def test_a_job_takes_its_datasets_rig_when_they_share_one(client, rig):
    other = client.post("/api/v1/rigs/presets/paper", params={"name": "second rig"}).json()
    points = b"axis,velocity,force\ny1,0.01,40\ny1,-0.01,-40\n"

    def friction(rig_id):
        data = {"kind": "friction"} | ({"rig_id": str(rig_id)} if rig_id else {})
        return client.post("/api/v1/datasets", data=data, files={"file": ("f.csv", points)}).json()["id"]

    a, b, c, loose = friction(rig["id"]), friction(rig["id"]), friction(other["id"]), friction(None)
    same = client.post("/api/v1/jobs", json={"kind": "friction_fit", "dataset_ids": [a, b]}).json()
    assert same["rig_id"] == rig["id"] and same["rig_revision"] == 1
    assert client.post("/api/v1/jobs", json={"kind": "friction_fit", "dataset_ids": [a, c]}).json()["rig_id"] is None
    assert client.post("/api/v1/jobs", json={"kind": "friction_fit", "dataset_ids": [a, loose]}).json()["rig_id"] is None
    named = client.post("/api/v1/jobs", json={"kind": "friction_fit", "rig_id": other["id"], "dataset_ids": [a]}).json()
    assert named["rig_id"] == other["id"]  # a rig the request names wins


@pytest.mark.parametrize(
    "params, fields, words",
    [
        # the probe's 1e-9 s control period failed at run time asking 447 GiB
        ({"dt_s": 1e-9}, {"params.dt_s"}, "greater than or equal to 0.000001"),
        # 60 s at 10 us: 6 M periods x 12 outputs = 72 M values, above the default ceiling of 50 M
        ({"duration_s": 60.0, "dt_s": 1e-5}, {"params.duration_s", "params.dt_s"}, "7.2e+07 values"),
        # a move at 1 um/s: 2e5 s of simulated time, refused before it is built
        ({"trajectory": {"kind": "trapezoid", "v_max": 1e-6}}, {"params.trajectory"}, "control periods"),
        ({"time_limit_s": 1e6}, {"params.time_limit_s"}, "above this server's ceiling of 3600 s"),
    ],
)
def test_a_job_beyond_the_servers_ceilings_is_refused_naming_the_parameter(client, params, fields, words):
    rig = client.post("/api/v1/rigs/presets/paper").json()
    r = client.post("/api/v1/jobs", json={"kind": "simulate", "rig_id": rig["id"], "params": params})
    assert r.status_code == 422, r.text
    assert fields <= {e["field"] for e in r.json()["errors"]} and words in r.json()["detail"], r.json()
    assert client.get("/api/v1/jobs").json()["total"] == 0


def test_the_30_s_simulation_at_10_us_and_a_raised_time_limit_are_accepted(client):
    rig = client.post("/api/v1/rigs/presets/paper").json()
    r = client.post("/api/v1/jobs", json={"kind": "simulate", "rig_id": rig["id"],
                                          "params": {"duration_s": 30.0, "dt_s": 1e-5, "time_limit_s": 1800}})
    assert r.status_code == 202, r.text
    assert r.json()["params"]["time_limit_s"] == 1800
    kinds = {k["name"]: k for k in client.get("/api/v1/jobs/kinds").json()}
    assert kinds["simulate"]["time_limit_s"] == 900 and "time_limit_s" in kinds["simulate"]["params_schema"]["properties"]
