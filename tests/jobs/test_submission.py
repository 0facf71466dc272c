"""Submitting, listing and cancelling jobs through the API (no engine running)."""

import json

import numpy as np
import pytest

from ddfs.jobs.kinds.frf_estimate import FrfEstimateParams, welch_cost
from ddfs.jobs.registry import InputSize
from tests.api.helpers import sweep_csv, upload_ok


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


def _reference_csv(span_s: float) -> bytes:
    """A sync_error record of 5 samples whose time axis covers ``span_s``: a few bytes that ask
    for ``span_s / dt_s`` control periods."""
    t = np.linspace(0.0, span_s, 5)
    rows = "\n".join(f"{v:.9g},0,0,0,0" for v in t)
    return f"time [s],y1_ref [m],y1 [m],y2_ref [m],y2 [m]\n{rows}\n".encode()


@pytest.mark.parametrize("kind", ["sync_compare", "simulate"])
def test_a_closed_loop_job_on_a_long_reference_is_refused_naming_the_dataset_and_dt(client, kind):
    rig = client.post("/api/v1/rigs/presets/paper").json()
    long = upload_ok(client, _reference_csv(2000.0), kind="sync_error", filename="long.csv", rig_id=str(rig["id"]),
                     meta=json.dumps({"X_g": 0.0}))
    short = upload_ok(client, _reference_csv(1.0), kind="sync_error", filename="short.csv", rig_id=str(rig["id"]),
                      meta=json.dumps({"X_g": 0.0}))
    # 2000 s at the default 0.1 ms: 2e7 periods x 12 outputs (x 2 models for sync_compare), above 5e7
    r = client.post("/api/v1/jobs", json={"kind": kind, "rig_id": rig["id"], "dataset_ids": [long["id"]], "params": {}})
    assert r.status_code == 422, r.text
    assert {"dataset_ids", "params.dt_s"} <= {e["field"] for e in r.json()["errors"]}
    assert "over 1 reference(s)" in r.json()["detail"] and "DDFS_JOB_MAX_VALUES" in r.json()["detail"]
    assert client.get("/api/v1/jobs").json()["total"] == 0
    # the same job on a 1 s reference is well below it; simulate's duration_s shortens the long one
    ok = client.post("/api/v1/jobs", json={"kind": kind, "rig_id": rig["id"], "dataset_ids": [short["id"]], "params": {}})
    assert ok.status_code == 202, ok.text
    if kind == "simulate":
        cut = client.post("/api/v1/jobs", json={"kind": kind, "rig_id": rig["id"], "dataset_ids": [long["id"]],
                                                "params": {"duration_s": 10.0}})
        assert cut.status_code == 202, cut.text


@pytest.mark.parametrize("kind, prefix", [("frf_estimate", ""), ("modal_extract", "frf.")])
def test_a_welch_estimate_of_too_many_segments_is_refused_naming_segment_and_overlap(client, kind, prefix):
    content, _ = sweep_csv(n=20000, fs=1000.0)
    ds = upload_ok(client, content, kind="sweep_sine", meta=json.dumps({"inputs": ["u1"], "outputs": ["y1", "y2"]}))

    def frf_params(**frf):
        return {"frf": frf} if prefix else frf

    # 10 s segments moved one sample at a time: 10,001 segments x 5,001 lines x 4 channels, complex
    r = client.post("/api/v1/jobs", json={"kind": kind, "dataset_ids": [ds["id"]],
                                          "params": frf_params(segment_s=10.0, overlap=0.9999)})
    assert r.status_code == 422, r.text
    assert {f"params.{prefix}segment_s", f"params.{prefix}overlap", "dataset_ids"} <= {e["field"] for e in r.json()["errors"]}
    assert "Welch segments" in r.json()["detail"]
    assert client.get("/api/v1/jobs").json()["total"] == 0
    ok = client.post("/api/v1/jobs", json={"kind": kind, "dataset_ids": [ds["id"]], "params": frf_params(segment_s=1.0, overlap=0.5)})
    assert ok.status_code == 202, ok.text


@pytest.mark.parametrize(
    "params, meta, n_channels",
    [
        ({}, {"inputs": ["u1"], "outputs": ["y1", "y2"]}, 3),  # the temperature is no response it uses
        ({}, {"inputs": ["u1"]}, 4),  # every channel but the time and the excitation
        ({"inputs": ["u1", "y1"], "outputs": ["y2", "temp"], "estimator": "H2"}, {}, 4),  # H2 sums Gyy too: work, not held
    ],
)
def test_the_welch_cost_counts_the_segment_spectra_of_the_channels_the_estimate_reads(params, meta, n_channels):
    """20 s at 1 kHz in 1 s segments at 50 % overlap: 39 segments x 501 lines x 2 (complex) x the
    channels the job reads, not the stored channels but one."""
    ranges = {name: (0.0, 1.0) for name in ("time", "u1", "y1", "y2", "temp")}
    ds = InputSize(id=1, kind="sweep_sine", n_samples=20000, sample_rate=1000.0, ranges=ranges, meta=meta)
    cost = welch_cost(FrfEstimateParams(**params), [ds])
    assert cost.values == 39 * 501 * 2 * n_channels
    assert "39 Welch segments" in cost.what


@pytest.mark.parametrize(
    "kind, params, field",
    [
        ("frf_estimate", {"segment_s": 1e-9}, "params.segment_s"),
        ("frf_estimate", {"segment_s": 1e9}, "params.segment_s"),
        ("frf_estimate", {"block_length_s": 1e9}, "params.block_length_s"),
        ("frf_estimate", {"force_window_s": 1e-12}, "params.force_window_s"),
        ("frf_estimate", {"pre_trigger_s": 1e9}, "params.pre_trigger_s"),
        ("frf_estimate", {"exponential_tau_s": 1e9}, "params.exponential_tau_s"),
        ("modal_extract", {"window_tau_s": 1e9}, "params.window_tau_s"),
        ("modal_extract", {"frf": {"segment_s": 1e-9}}, "params.frf.segment_s"),
        ("model_update", {"targets": [{"modes": [{"frequency_hz": 10.0}]}] * 101}, "params.targets"),
        ("modal_compare", {"fit_on": [{"Z_g": 0.0, "X_g": 0.0}] * 101}, "params.fit_on"),
        ("modal_compare", {"models": ["paper"] * 3}, "params.models"),
    ],
)
def test_every_time_and_list_parameter_is_bounded_in_its_schema(client, kind, params, field):
    r = client.post("/api/v1/jobs", json={"kind": kind, "params": params})
    assert r.status_code == 422, r.text
    assert field in {e["field"] for e in r.json()["errors"]}, r.json()


@pytest.mark.parametrize("kind, params, field", [
    ("frf_estimate", {"window": "nope"}, "params.window"),
    ("modal_extract", {"frf": {"window": "kaiser"}}, "params.frf.window"),  # a window without its parameter
])
def test_a_window_scipy_does_not_know_is_refused_at_submission(client, kind, params, field):
    """The spectra's SpectraError for the window name is a 422 naming the field, nothing stored
    (it was a scipy ValueError when the job ran: an internal error)."""
    r = client.post("/api/v1/jobs", json={"kind": kind, "params": params})
    assert r.status_code == 422, r.text
    assert field in {e["field"] for e in r.json()["errors"]}, r.json()
    assert "is not a scipy.signal.get_window window" in r.json()["detail"]
    assert client.get("/api/v1/jobs").json()["total"] == 0


def test_a_bench_sweep_of_thirteen_channels_is_under_the_default_ceiling():
    """90 s at 10 kHz of one excitation and twelve responses in the default 1 s segments at 50 %
    overlap: 179 segments x 5001 lines x 2 x 13 = 2.3e7 values, under the default 5e7 (a count of
    the products of the sums beside the spectra made it 5.6e7, and the server refused it)."""
    from ddfs.settings import Settings

    names = ["time", "u1"] + [f"y{k}" for k in range(1, 13)]
    ds = InputSize(id=1, kind="sweep_sine", n_samples=900_000, sample_rate=10_000.0,
                   ranges={n: (0.0, 1.0) for n in names}, meta={"inputs": ["u1"]})
    cost = welch_cost(FrfEstimateParams(), [ds])
    assert cost.values == 179 * 5001 * 2 * 13 <= Settings().job_max_values


@pytest.mark.parametrize("value, words", [(1.5, "less than or equal to 1"), (-0.1, "greater than or equal to 0"),
                                          ("abc", "a valid number"), ("NaN", "finite number"), (float("nan"), "finite number"),
                                          (None, "a valid number")])
def test_modal_extracts_min_mpc_outside_0_to_1_is_refused_naming_it(client, value, words):
    """The shape test's threshold (mode_confirmation.MIN_MPC) is a job parameter, an MPC between 0 and 1:
    anything else is a 422 naming params.min_mpc, and nothing is stored. A NaN in the JSON body (Python's
    json writes it) is refused like the word."""
    body = json.dumps({"kind": "modal_extract", "params": {"min_mpc": value}})  # allow_nan: NaN as a bare token
    r = client.post("/api/v1/jobs", content=body, headers={"Content-Type": "application/json"})
    assert r.status_code == 422, r.text
    problem = r.json()
    assert "params.min_mpc" in {e["field"] for e in problem["errors"]} and "min_mpc" in problem["detail"], problem
    assert words in " ".join(e["message"] for e in problem["errors"]), problem
    assert client.get("/api/v1/jobs").json()["total"] == 0


def test_modal_extracts_min_mpc_is_a_dimensionless_parameter_with_its_default_and_is_stored(client):
    from ddfs.science.identification.mode_confirmation import MIN_MPC

    kind = {k["name"]: k for k in client.get("/api/v1/jobs/kinds").json()}["modal_extract"]
    field = kind["params_schema"]["properties"]["min_mpc"]
    assert (field["minimum"], field["maximum"], field["unit"], field["default"]) == (0, 1, "", MIN_MPC)
    assert "MPC" in field["description"] and "non-proportional damping" in field["description"]
    assert kind["params_defaults"]["min_mpc"] == MIN_MPC
    ds = upload_ok(client, sweep_csv()[0], kind="sweep_sine", meta=json.dumps({"inputs": ["u1"], "outputs": ["y1"]}))
    for asked, stored in (({}, MIN_MPC), ({"min_mpc": 0}, 0.0), ({"min_mpc": 0.3}, 0.3), ({"min_mpc": 1}, 1.0)):
        r = client.post("/api/v1/jobs", json={"kind": "modal_extract", "dataset_ids": [ds["id"]], "params": asked})
        assert r.status_code == 202, r.text
        assert r.json()["params"]["min_mpc"] == stored
        assert client.get(f"/api/v1/jobs/{r.json()['id']}").json()["params"]["min_mpc"] == stored
