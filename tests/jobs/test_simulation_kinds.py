"""The closed-loop kinds end to end (issue 16): submitted through the API, run by the real runner,
read back typed with their figures; bad input refused (422) or failed with the reason."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from ddfs.ingest.writers import write_measurement
from ddfs.jobs.runner import execute_job
from ddfs.science.virtual_bench import pitch_error_run, sync_error_run
from ddfs.science.virtual_bench.record import jsonable
from tests.api.helpers import store_counts
from tests.science.control.rigs import closed_loop_rig


def _rig(client) -> dict:
    r = client.post("/api/v1/rigs", json={"name": "paper rig, reflected rotor", "parameters": closed_loop_rig().to_dict()})
    assert r.status_code == 201, r.text
    return r.json()


def _submit(client, kind, rig_id, params=None, dataset_ids=()):
    return client.post("/api/v1/jobs", json={"kind": kind, "rig_id": rig_id, "dataset_ids": list(dataset_ids),
                                             "params": params or {}})


def _run(client, db, kind, rig_id, params=None, dataset_ids=(), status="succeeded") -> dict:
    r = _submit(client, kind, rig_id, params, dataset_ids)
    assert r.status_code == 202, r.text
    execute_job(db[1], r.json()["id"], worker_id="test", heartbeat_s=None)
    job = client.get(f"/api/v1/jobs/{r.json()['id']}").json()
    assert job["status"] == status, job["error"] or job
    return job


def _upload_record(client, rig_id, record, tmp_path) -> int:
    path = tmp_path / f"{record.name}.csv"
    write_measurement(record.measurement, path, "csv")
    with path.open("rb") as f:
        r = client.post("/api/v1/datasets", data={"kind": record.kind, "rig_id": str(rig_id), "name": record.name,
                                                  "meta": json.dumps(jsonable(record.meta))}, files={"file": (path.name, f)})
    assert r.status_code == 201, r.text
    return r.json()["id"]


def test_simulate_stores_its_run_as_a_sync_error_dataset_with_lineage(client, db):
    rig = _rig(client)
    job = _run(client, db, "simulate", rig["id"], {"controller": "ccsmc", "duration_s": 1.0, "Z_g": 0.15, "X_g": 0.1})
    res = job["result"]
    assert res["controller"] == "ccsmc" and res["spectral_radius"] < 1 and res["Z_g"] == 0.15
    assert all(np.isfinite(v) and v >= 0 for v in res["metrics"].values())
    assert res["metrics"]["pitch_max"] > 0  # Z_g > 0 pitches the stage
    (ds_id,) = job["output_dataset_ids"]
    ds = client.get(f"/api/v1/datasets/{ds_id}").json()
    assert ds["kind"] == "sync_error" and ds["source_job_id"] == job["id"] and ds["meta"]["controller"] == "ccsmc"
    data = client.get(f"/api/v1/datasets/{ds_id}/data", params={"max_points": 20000}).json()["channels"]
    assert {"y1_ref", "y1", "y2_ref", "y2", "theta_gx"} <= set(data)
    sync = np.array(data["y2"]) - np.array(data["y1"])
    assert np.max(np.abs(sync)) == pytest.approx(res["metrics"]["sync_max"], rel=1e-9)
    views = client.get(f"/api/v1/jobs/{job['id']}/figures").json()
    assert {f["id"] for f in views["figures"]} == {"errors", "pitch"} and views["tables"]


def test_controller_compare_reports_table7_and_ccsmc_synchronises_better(client, db):
    rig = _rig(client)
    job = _run(client, db, "controller_compare", rig["id"], {"X_g": rig["parameters"]["L"] / 8})
    rows = {r["controller"]: r for r in job["result"]["rows"]}
    assert set(rows) == {"nccsmc", "ccsmc"}
    assert rows["ccsmc"]["sync_max"] < rows["nccsmc"]["sync_max"]
    assert rows["ccsmc"]["tracking_avg"] < rows["nccsmc"]["tracking_avg"]
    tables = {t["id"] for t in client.get(f"/api/v1/jobs/{job['id']}/figures").json()["tables"]}
    assert tables == {"table7", "paper_table7"}


def test_pitch_study_grid_with_a_measured_run_in_table5_layout(client, db, tmp_path):
    rig = _rig(client)
    from ddfs.science.rig import RigParameters
    truth = RigParameters.from_dict(rig["parameters"])
    measured = pitch_error_run(truth, np.random.default_rng(3), Z_g=0.3, X_g=0.0, angle_noise_rad=0.0, sample_rate_hz=10000.0)
    ds_id = _upload_record(client, rig["id"], measured, tmp_path)
    job = _run(client, db, "pitch_study", rig["id"], {"Z_g_values": [0.0, 0.15, 0.3], "X_g_values": [0.0, 0.2]},
               dataset_ids=[ds_id])
    res = job["result"]
    pitch = np.array(res["pitch_max"])
    assert pitch.shape == (2, 3) and np.all(np.diff(pitch, axis=1) > 0)  # grows with Z_g (Table 5)
    points = [r for r in res["rows"] if r["row"] == "point"]
    variation = [r for r in res["rows"] if r["row"] != "point"]
    assert len(points) == 6 and len(variation) == 2
    (match,) = [r for r in points if r["measured"] is not None]
    # the measured run was made by the same closed loop on the same rig: the study reproduces it
    assert match["Z_g"] == 0.3 and match["X_g"] == 0.0 and match["relative_error"] < 1e-6
    assert variation[1]["simulated"] == pytest.approx(pitch[:, 2].max() - pitch[:, 0].min(), rel=0.5)


def test_sync_compare_reproduces_closed_loop_runs_of_its_own_rig(client, db, tmp_path):
    rig = _rig(client)
    from ddfs.science.rig import RigParameters
    truth = RigParameters.from_dict(rig["parameters"])
    ids = [_upload_record(client, rig["id"], sync_error_run(truth, np.random.default_rng(k), X_g=x, duration_s=2.0,
                                                            sample_rate_hz=5000.0, scale_noise_m=0.0), tmp_path)
           for k, x in enumerate((0.0, truth.L / 2))]
    job = _run(client, db, "sync_compare", rig["id"], {}, dataset_ids=ids)
    rows = job["result"]["rows"]
    assert len(rows) == 4 and job["result"]["controller_by_dataset"] == {str(i): "pid" for i in ids}
    for r in rows:
        # the 5-DOF model is the truth here: only the 0.1 um quantisation of the scales differs
        assert abs(r["paper"] - r["measured"]) < 1.5e-7, r
    far = [r for r in rows if r["X_g"] > 0 and r["statistic"] == "max"][0]
    near = [r for r in rows if r["X_g"] == 0 and r["statistic"] == "max"][0]
    assert far["paper"] > near["paper"]  # Fig. 18: the error grows towards the side
    assert client.get(f"/api/v1/jobs/{job['id']}/figures").status_code == 200


def test_bad_input_is_refused_or_fails_with_the_reason_and_stores_nothing(client, db):
    rig = _rig(client)
    for params, word in (({"controller": "lqr"}, "controller"), ({"dt_s": 2e-4}, "dt_s"),
                         ({"controller": "pid", "gains": {"K_x": 1}}, "K_x"), ({"plant": {"colour": 1}}, "colour")):
        r = _submit(client, "simulate", rig["id"], params)
        assert r.status_code == 422 and word in r.text, r.text
    with db[1]() as session:
        before = store_counts(session)
    job = _run(client, db, "simulate", rig["id"], {"controller": "pid", "gains": {"K_v": 3e4}, "duration_s": 0.5},
               status="failed")
    assert "diverged" in job["error"] and "K_v" in job["error"] and job["result"] is None
    with db[1]() as session:
        assert store_counts(session) == before
    # a sync_error dataset without the configuration it was measured at
    csv = "time,y1_ref,y1,y2_ref,y2\n" + "\n".join(f"{t * 1e-3},0,0,0,0" for t in range(20))
    ds = client.post("/api/v1/datasets", data={"kind": "sync_error", "rig_id": str(rig["id"])},
                     files={"file": ("s.csv", io.BytesIO(csv.encode()))}).json()
    job = _run(client, db, "sync_compare", rig["id"], {}, dataset_ids=[ds["id"]], status="failed")
    assert "meta.X_g" in job["error"]



def test_simulate_follows_the_reference_of_a_recorded_run(client, db, tmp_path):
    rig = _rig(client)
    from ddfs.science.rig import RigParameters
    truth = RigParameters.from_dict(rig["parameters"])
    run = sync_error_run(truth, np.random.default_rng(4), X_g=0.1, duration_s=1.0, scale_noise_m=0.0)
    ds_id = _upload_record(client, rig["id"], run, tmp_path)
    job = _run(client, db, "simulate", rig["id"], {"controller": "pid"}, dataset_ids=[ds_id])
    assert job["result"]["X_g"] == 0.1 and job["result"]["duration_s"] == pytest.approx(1.0, abs=2e-4)
    # the same closed loop on the same reference: the recorded synchronous error is reproduced
    assert abs(job["result"]["metrics"]["sync_max"] - run.truth["metrics"]["sync_max"]) < 1.5e-7
    pitch = _upload_record(client, rig["id"], pitch_error_run(truth, np.random.default_rng(5)), tmp_path)
    assert _submit(client, "simulate", rig["id"], {}, [pitch]).status_code == 422  # not a reference
