"""A long job never holds the store and always ends: with real servers and workers (auth on), a
30 s closed-loop simulation at 10 us (3 M control periods, 36 M values) runs while engineers
edit, sign in and upload, each of their writes succeeding, the PATCH and the upload no slower
than with no job running (within the issue's 1 s), and a cancel ends it, its process included,
within 2 s. A job past
its time limit is ended the same way."""

from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

import httpx
import pytest

from tests.api.helpers import sweep_csv
from tests.jobs.procs import PASSWORD, Server, Worker, admin_token, running, wait_for
from tests.science.control.rigs import closed_loop_rig
from tests.tolerances import JOB_ADDED_WRITE_DELAY_S, JOB_CANCEL_S

pytestmark = pytest.mark.slow
META = json.dumps({"inputs": ["u1"], "outputs": ["y1", "y2"]})
ROUNDS = 3
STARTED_TIMEOUT_S = 300.0


def _engines(url: str, tmp_path):
    if url.startswith("sqlite"):
        return (Server(url, tmp_path, DDFS_AUTH="on", DDFS_HEARTBEAT_S="1"),)
    return (Server(url, tmp_path, DDFS_AUTH="on", DDFS_JOB_WORKERS="0"), Worker(url, tmp_path, DDFS_HEARTBEAT_S="1"))


def _write_round(api: httpx.Client, base: str, dataset_id: int, n: int) -> dict[str, float]:
    """A PATCH, a sign-in and an upload; each must succeed. Returns their durations, s."""
    writes = {
        "patch": lambda: api.patch(f"/datasets/{dataset_id}", json={"name": f"renamed {n}"}),
        "sign-in": lambda: httpx.post(base + "/api/v1/auth/login", json={"name": "ada", "password": PASSWORD}, timeout=60),
        "upload": lambda: api.post("/datasets", data={"kind": "sweep_sine", "name": f"run {n}", "meta": META},
                                   files={"file": (f"run{n}.csv", sweep_csv(n=2000, seed=n)[0])}),
    }
    took = {}
    for what, send in writes.items():
        t0 = time.perf_counter()
        r = send()
        took[what] = time.perf_counter() - t0
        assert r.status_code in (200, 201), (what, r.status_code, r.text)
    return took


def _medians(rounds: list[dict[str, float]]) -> dict[str, float]:
    return {what: statistics.median(r[what] for r in rounds) for what in rounds[0]}


@pytest.mark.parametrize("fresh_db_url", ["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)], indirect=True)
def test_writes_go_on_while_a_30_s_simulation_runs_and_a_cancel_ends_it(fresh_db_url, tmp_path):
    token = admin_token(fresh_db_url, tmp_path)
    procs = _engines(fresh_db_url, tmp_path)
    base = procs[0].base
    with running(*procs), httpx.Client(base_url=base + "/api/v1", headers={"Authorization": f"Bearer {token}"}, timeout=60) as api:
        rig = api.post("/rigs", json={"name": "closed-loop rig", "parameters": closed_loop_rig().to_dict()}).json()
        ds = api.post("/datasets", data={"kind": "sweep_sine", "meta": META}, files={"file": ("a.csv", sweep_csv(n=2000)[0])}).json()
        quiet = [_write_round(api, base, ds["id"], n) for n in range(ROUNDS)]

        r = api.post("/jobs", json={"kind": "simulate", "rig_id": rig["id"], "params": {"duration_s": 30.0, "dt_s": 1e-5}})
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]
        wait_for(lambda: api.get(f"/jobs/{job_id}").json()["status"] == "running", timeout=STARTED_TIMEOUT_S, what="the job running")
        busy = [_write_round(api, base, ds["id"], ROUNDS + n) for n in range(ROUNDS)]
        assert api.get(f"/jobs/{job_id}").json()["status"] == "running"  # the writes were made while it ran

        asked = time.monotonic()
        assert api.post(f"/jobs/{job_id}/cancel").status_code in (200, 202)
        job = wait_for(lambda: (j := api.get(f"/jobs/{job_id}").json())["status"] != "running" and j, timeout=60, interval=0.05,
                       what="the job ended")
        ended_after_s = time.monotonic() - asked

    print(f"writes with no job (median, s): {_medians(quiet)}; during the job: {_medians(busy)}; cancel took {ended_after_s:.2f} s")
    assert job["status"] == "cancelled" and job["output_dataset_ids"] == [], job
    assert ended_after_s < JOB_CANCEL_S
    # What the store could make wait. A sign-in's argon2 runs on a thread at nice 10, below the
    # job's process: its added time is CPU given to the job, not a lock; it must succeed (above).
    for what in ("patch", "upload"):
        during, before = _medians(busy)[what], _medians(quiet)[what]
        assert during < before + JOB_ADDED_WRITE_DELAY_S, (what, during, before)


@pytest.mark.parametrize("fresh_db_url", ["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)], indirect=True)
def test_a_job_past_its_time_limit_is_ended_and_fails_saying_so(fresh_db_url, tmp_path):
    token = admin_token(fresh_db_url, tmp_path)
    log = tmp_path / "exec.log"
    procs = _engines(fresh_db_url, tmp_path)
    with running(*procs), httpx.Client(base_url=procs[0].base + "/api/v1", headers={"Authorization": f"Bearer {token}"},
                                       timeout=60) as api:
        r = api.post("/jobs", json={"kind": "test_slow", "params": {"seconds": 120, "steps": 1000, "log_path": str(log),
                                                                    "time_limit_s": 2}})
        assert r.status_code == 202, r.text
        job = wait_for(lambda: (j := api.get(f"/jobs/{r.json()['id']}").json())["status"] in ("succeeded", "failed", "cancelled") and j,
                       timeout=STARTED_TIMEOUT_S, what="the job ended")
    assert job["status"] == "failed" and "time limit of 2 s" in job["error"], job
    (line,) = log.read_text().splitlines()
    pid = int(line.split()[2])
    assert not Path(f"/proc/{pid}").exists() or Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
