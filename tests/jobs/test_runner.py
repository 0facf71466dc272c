"""The job runner called directly: results, failures, and the claim that makes a job run once."""

import threading

import pytest

from ddfs.jobs.context import JobCancelled
from ddfs.jobs.runner import ProgressWriter, claim_job, execute_job
from ddfs.services import jobs as jobs_service
from ddfs.services import rigs as rigs_service
from ddfs.storage import jobs as repo
from ddfs.storage.database import make_engine, make_session_factory
from ddfs.storage.migrate import upgrade
from tests.jobs.procs import wait_for

#: A report kept is on the job's row within PROGRESS_MIN_INTERVAL_S (0.2 s); room for a loaded host.
REPORT_SHOWN_S = 20.0


@pytest.fixture
def factory(db):
    return db[1]


def _submit(factory, **kw):
    with factory() as s:
        rig = rigs_service.create_paper_preset(session=s)
        job = jobs_service.submit(session=s, kind="modal_analysis", rig_id=rig.id, dataset_ids=[], params=kw, backend="inprocess")
        s.commit()
        return job.id, rig.id


def test_a_job_runs_and_records_its_provenance(factory):
    job_id, rig_id = _submit(factory, Z_g=0.1)
    out = execute_job(factory, job_id, worker_id="test", heartbeat_s=None)
    assert out.status == "succeeded"
    with factory() as s:
        job = repo.get(s, job_id)
        assert job.status == "succeeded" and job.progress == 1.0 and job.attempts == 1
        freqs = [m["frequency_hz"] for m in job.result["modes"]]
        assert freqs == sorted(freqs) and freqs[0] == 0.0  # the rigid-body mode, deflated exactly (dynamics/modal.py)
        prov = job.result["provenance"]
        assert prov["rig_id"] == rig_id and prov["rig_revision"] == 1 and prov["code_version"]


def test_a_finished_job_is_not_run_again(factory):
    job_id, _ = _submit(factory)
    assert execute_job(factory, job_id, worker_id="a", heartbeat_s=None).status == "succeeded"
    assert execute_job(factory, job_id, worker_id="b", heartbeat_s=None).status == "skipped"
    with factory() as s:
        assert repo.get(s, job_id).attempts == 1


def test_a_running_job_with_a_fresh_heartbeat_cannot_be_claimed(factory):
    job_id, _ = _submit(factory)
    with factory() as s:
        assert repo.claim(s, job_id, worker_id="a", stale_after_s=60) == 1
        assert repo.claim(s, job_id, worker_id="b", stale_after_s=60) is None
        # ... but once the heartbeat is stale, it can, and the old owner can no longer finish.
        assert repo.claim(s, job_id, worker_id="b", stale_after_s=-1) == 2
        assert repo.finish(s, job_id, worker_id="a", attempt=1, status="succeeded", result={}) is False
        assert repo.finish(s, job_id, worker_id="b", attempt=2, status="succeeded", result={"ok": 1}) is True
        s.commit()


def test_invalid_rig_data_fails_the_job_with_a_reason(factory):
    job_id, rig_id = _submit(factory, X_g=5.0)  # beyond L/2: the science core refuses it
    out = execute_job(factory, job_id, worker_id="t", heartbeat_s=None)
    assert out.status == "failed"
    with factory() as s:
        job = repo.get(s, job_id)
        assert job.status == "failed" and "X_g" in job.error and "\n" not in job.error


def test_a_cancelled_job_whose_worker_died_is_closed_not_stuck(factory):
    job_id, _ = _submit(factory)
    with factory() as s:
        assert repo.claim(s, job_id, worker_id="a", stale_after_s=60) == 1
        repo.cancel(s, repo.get(s, job_id))  # cancel requested while running ...
        s.commit()
    # ... and the worker dies: the next look closes it as cancelled instead of "busy" for ever.
    with factory() as s:
        assert repo.settle_abandoned(s, stale_after_s=-1) == 1
        s.commit()
        assert repo.get(s, job_id).status == "cancelled"


def test_a_job_whose_worker_keeps_dying_fails_after_the_attempt_limit(factory):
    job_id, _ = _submit(factory)
    with factory() as s:
        for attempt in range(1, repo.MAX_ATTEMPTS + 1):
            assert repo.claim(s, job_id, worker_id=f"w{attempt}", stale_after_s=-1) == attempt
        assert repo.claim(s, job_id, worker_id="again", stale_after_s=-1) is None
        assert repo.settle_abandoned(s, stale_after_s=-1) == 1
        job = repo.get(s, job_id)
        s.refresh(job)
        assert job.status == "failed" and str(repo.MAX_ATTEMPTS) in job.error
        s.commit()


def test_jobs_a_stopping_server_cut_off_are_queued_again_without_using_an_attempt(factory):
    running, cancelled, elsewhere = _submit(factory)[0], _submit(factory)[0], _submit(factory)[0]
    with factory() as s:
        for job_id in (running, cancelled, elsewhere):
            repo.claim(s, job_id, worker_id="server-a" if job_id != elsewhere else "server-b", stale_after_s=60)
        repo.cancel(s, repo.get(s, cancelled))
        assert repo.release(s, [running, cancelled, elsewhere], worker_id="server-a") == 2
        s.commit()
    with factory() as s:
        jobs = {j: repo.get(s, j) for j in (running, cancelled, elsewhere)}
        assert (jobs[running].status, jobs[running].attempts, jobs[running].worker_id) == ("queued", 0, None)
        assert jobs[cancelled].status == "cancelled"
        assert (jobs[elsewhere].status, jobs[elsewhere].attempts) == ("running", 1)  # not this server's
    # the next run of the released job is its first attempt
    assert execute_job(factory, running, worker_id="server-c", heartbeat_s=None).status == "succeeded"
    with factory() as s:
        assert repo.get(s, running).attempts == 1


def test_nan_in_a_result_reaches_the_api_as_null(test_kinds, client, db):
    job = client.post("/api/v1/jobs", json={"kind": "test_nan"}).json()
    assert execute_job(db[1], job["id"], worker_id="t", heartbeat_s=None).status == "succeeded"
    r = client.get(f"/api/v1/jobs/{job['id']}")
    assert r.status_code == 200 and r.json()["result"]["undefined"] is None and r.json()["result"]["values"] == [1.0, None]
    assert client.get("/api/v1/jobs").status_code == 200


def test_only_the_sciences_refusal_is_bad_input_and_a_bug_is_an_internal_error_logged_with_its_traceback(test_kinds, client, db,
                                                                                                       caplog):
    refused = client.post("/api/v1/jobs", json={"kind": "test_refused"}).json()
    assert execute_job(db[1], refused["id"], worker_id="t", heartbeat_s=None).status == "failed"
    body = client.get(f"/api/v1/jobs/{refused['id']}").json()
    assert body["error"] == "InvalidInput: distance_m must be > 0, got -1.0" and body["traceback"] is None
    assert "internal error" not in caplog.text

    broken = client.post("/api/v1/jobs", json={"kind": "test_broken"}).json()
    assert execute_job(db[1], broken["id"], worker_id="t", heartbeat_s=None).status == "failed"
    body = client.get(f"/api/v1/jobs/{broken['id']}").json()
    assert body["error"].startswith("internal error: ValueError: operands could not be broadcast"), body["error"]
    assert "Traceback" in body["traceback"] and "run_broken" in body["traceback"]
    assert f"job {broken['id']} failed with an internal error" in caplog.text and "run_broken" in caplog.text


def test_the_last_report_before_a_silent_step_is_written_without_a_supervisor(test_kinds, fresh_db_url, tmp_path):
    """A job run here (no supervisor) reports twice at once, then "holding" at once, then says
    nothing for a long step: the row shows "holding" during the step (the writer's throttle
    dropped it before, and the row said "step 1 of 2" until the job ended). Its own database,
    for the job's thread and this one to commit and read at the same time."""
    engine = make_engine(fresh_db_url)
    upgrade(engine)
    factory, release = make_session_factory(engine), tmp_path / "release"
    try:
        with factory() as s:
            job_id = jobs_service.submit(session=s, kind="test_slow", rig_id=None, dataset_ids=[], backend="inprocess",
                                         params={"seconds": 0.0, "steps": 2, "hold_s": 60.0, "release_path": str(release)}).id
            s.commit()
        outcome = []
        run = threading.Thread(target=lambda: outcome.append(execute_job(factory, job_id, worker_id="t", heartbeat_s=None)))
        run.start()

        def row():
            with factory() as s:
                return repo.get(s, job_id)

        try:
            held = wait_for(lambda: (j := row()).message == "holding" and j, timeout=REPORT_SHOWN_S, what="the last report shown")
            assert held.status == "running" and held.progress == 0.5
        finally:
            release.touch()
            run.join()
        assert outcome[0].status == "succeeded" and (row().status, row().message) == ("succeeded", "done")
        assert not [t for t in threading.enumerate() if t.name.startswith("ddfs-progress")]  # closed before the end
    finally:
        engine.dispose()


def test_a_cancel_the_writers_thread_finds_ends_the_job_cancelled_when_it_reports_nothing_more(test_kinds, fresh_db_url):
    """A report kept (made within PROGRESS_MIN_INTERVAL_S of the last) is written by the writer's
    thread, which finds the cancel asked meanwhile; the job reports nothing more, so the writer's
    close() at the end of its run returns it for run_claimed to raise (the job ended 'succeeded'
    before: the cancel was lost)."""
    engine = make_engine(fresh_db_url)
    upgrade(engine)
    factory = make_session_factory(engine)
    try:
        with factory() as s:
            job_id = jobs_service.submit(session=s, kind="test_slow", rig_id=None, dataset_ids=[], backend="inprocess",
                                         params={"seconds": 0.0, "steps": 1}).id
            s.commit()
        claim = claim_job(factory, job_id, worker_id="t", heartbeat_s=None)
        writer = ProgressWriter(factory, claim)
        writer(0.1, "written")
        with factory() as s:
            jobs_service.cancel(session=s, job_id=job_id)
            s.commit()
        writer(0.2, "kept")  # within the interval: the thread writes it, and finds the cancel
        writer.thread.join(timeout=REPORT_SHOWN_S)
        assert not writer.thread.is_alive()
        assert isinstance(writer.close(), JobCancelled)
    finally:
        engine.dispose()
