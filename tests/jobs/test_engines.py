"""The job engines with real processes: ``ddfs serve``'s own pool on SQLite, ``ddfs worker``
processes on PostgreSQL, and the faults each must survive."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import httpx
import pytest
from sqlalchemy import text

from ddfs.storage.database import make_engine
from ddfs.storage.migrate import upgrade
from tests.jobs.procs import Server, Worker, cmdline, running, wait_for
from tests.jobs.tcp_proxy import TcpProxy

pytestmark = pytest.mark.slow
JOB_TIMEOUT_S = 90.0
#: A report is on the job's row within a supervisor tick (0.5 s); room for a loaded host.
REPORT_SHOWN_S = 20.0


def _migrate(url: str) -> None:
    engine = make_engine(url)
    upgrade(engine)
    engine.dispose()


def _job(base: str, job_id: int) -> dict:
    return httpx.get(f"{base}/api/v1/jobs/{job_id}", timeout=10).json()


def _wait_status(base: str, job_id: int, statuses=("succeeded",), timeout=JOB_TIMEOUT_S) -> dict:
    return wait_for(lambda: (j := _job(base, job_id))["status"] in statuses and j, timeout=timeout, what=f"job {job_id} in {statuses}")


def _wait_computing(base: str, job_id: int) -> dict:
    """Until the job has reported progress: it is inside its computation, not just claimed."""
    return wait_for(lambda: (j := _job(base, job_id))["progress"] > 0 and j, timeout=JOB_TIMEOUT_S, what=f"job {job_id} computing")


def _submit(base: str, kind: str, **body) -> dict:
    r = httpx.post(f"{base}/api/v1/jobs", json={"kind": kind, **body}, timeout=10)
    assert r.status_code == 202, r.text
    return r.json()


def _executions(log_path, job_id: int) -> int:
    if not log_path.exists():
        return 0
    return sum(1 for line in log_path.read_text().splitlines() if line.split()[1] == str(job_id))


# --- embedded default: SQLite, the pool inside ddfs serve ------------------------------------

def test_the_last_report_before_a_silent_step_is_the_one_shown(tmp_path):
    """A report right after another (within the progress interval), then a long step that says
    nothing: the job's row shows the later report during the step (the job's process threw it
    away before, and the row said "step 2 of 2" for the whole step)."""
    server = Server(f"sqlite:///{tmp_path / 'ddfs.db'}", tmp_path)
    with running(server):
        job = _submit(server.base, "test_slow", params={"seconds": 0.4, "steps": 2, "hold_s": 60.0})
        held = wait_for(lambda: (j := _job(server.base, job["id"]))["message"] == "holding" and j,
                        timeout=REPORT_SHOWN_S, what="the last report shown")
        assert held["status"] == "running" and held["progress"] == 0.5
        assert httpx.post(f"{server.base}/api/v1/jobs/{job['id']}/cancel", timeout=30).status_code == 200
        _wait_status(server.base, job["id"], ("cancelled",))


def test_sqlite_serve_runs_jobs_in_its_pool_and_after_a_restart(tmp_path):
    url = f"sqlite:///{tmp_path / 'ddfs.db'}"
    server = Server(url, tmp_path)
    with running(server):
        rig = httpx.post(server.base + "/api/v1/rigs/presets/paper", timeout=60).json()
        job = _submit(server.base, "modal_analysis", rig_id=rig["id"], params={"Z_g": 0.3})
        done = _wait_status(server.base, job["id"])
        assert len(done["result"]["modes"]) == 5 and done["attempts"] == 1
        # The API keeps answering while a job computes in the pool: asked during the
        # computation (the job far from done before the answers and after them), it answers.
        # No timing assertion: the order of the answers is what the wait is about.
        slow = _submit(server.base, "test_slow", params={"seconds": 120.0, "steps": 1000})
        _wait_computing(server.base, slow["id"])
        assert httpx.get(server.base + "/api/v1/health", timeout=30).status_code == 200
        assert httpx.get(server.base + "/api/v1/datasets", timeout=30).status_code == 200
        during = _job(server.base, slow["id"])
        assert during["status"] == "running" and during["progress"] < 1
        assert httpx.post(f"{server.base}/api/v1/jobs/{slow['id']}/cancel", timeout=30).status_code == 200
        _wait_status(server.base, slow["id"], ("cancelled",))

    # Jobs queued while no server runs are taken by the next start.
    log = tmp_path / "exec.log"
    server = Server(url, tmp_path, DDFS_JOB_WORKERS="0")
    with running(server):
        queued = [_submit(server.base, "test_slow", params={"seconds": 0.2, "log_path": str(log)})["id"] for _ in range(3)]
        time.sleep(1.0)
        assert all(_job(server.base, j)["status"] == "queued" for j in queued)
    server = Server(url, tmp_path)
    with running(server):
        for j in queued:
            _wait_status(server.base, j)
            assert _executions(log, j) == 1


def test_sqlite_serve_killed_mid_job_finishes_it_after_restart(tmp_path):
    url = f"sqlite:///{tmp_path / 'ddfs.db'}"
    log = tmp_path / "exec.log"
    server = Server(url, tmp_path)
    job = _submit(server.base, "test_slow", params={"seconds": 3.0, "steps": 30, "log_path": str(log)})
    _wait_computing(server.base, job["id"])
    server.stop(signal.SIGKILL)
    server = Server(url, tmp_path)
    with running(server):
        done = _wait_status(server.base, job["id"])
        assert done["attempts"] == 2 and _executions(log, job["id"]) == 2 and done["result"]["slept_s"] == 3.0


def _assert_prepared_once_in_the_worker(base: str) -> None:
    """Each job of a kind with ``prepare`` finds it done, once, in its worker, before the fork."""
    for _ in range(3):
        done = _wait_status(base, _submit(base, "test_prepared")["id"])
        r = done["result"]
        assert r["pid"] != r["worker_pid"]  # a process of its own, forked from the worker
        assert (r["prepared_pid"], r["prepare_calls"]) == (r["worker_pid"], 1)


def test_the_pool_prepares_each_kind_once_before_it_forks_the_jobs(tmp_path):
    server = Server(f"sqlite:///{tmp_path / 'ddfs.db'}", tmp_path)
    with running(server):
        _assert_prepared_once_in_the_worker(server.base)


def _children(pid: int) -> set[int]:
    """Processes whose parent is ``pid`` (from /proc)."""
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.add(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_job_processes_end_with_the_server_even_when_only_the_server_is_signalled(tmp_path, sig):
    # Supervisors often signal the main process only; a job process left behind would hold
    # its memory (and, on SIGTERM mid-job, the job) forever.
    url = f"sqlite:///{tmp_path / 'ddfs.db'}"
    server = Server(url, tmp_path)
    try:
        job = _submit(server.base, "test_slow", params={"seconds": 30.0, "steps": 300})
        _wait_computing(server.base, job["id"])
        pool = {p for p in _children(server.proc.pid) if "spawn_main" in cmdline(p)}
        assert pool
        server.proc.send_signal(sig)  # the server's pid only, not its process group
        server.proc.wait(timeout=30)
        wait_for(lambda: not any(_alive(p) for p in pool), timeout=15, what="the job processes to exit")
    finally:
        server.stop(signal.SIGKILL)
    engine = make_engine(url)
    with engine.connect() as conn:
        status, attempts = conn.execute(text("SELECT status, attempts FROM jobs WHERE id = :i"), {"i": job["id"]}).one()
    engine.dispose()
    # a clean stop queues the job again without counting the attempt; a hard kill leaves it
    # running with a stopped heartbeat, to be taken again as stalled
    assert (status, attempts) == (("queued", 0) if sig == signal.SIGTERM else ("running", 1))
    server = Server(url, tmp_path)
    try:
        wanted = 1 if sig == signal.SIGTERM else 2
        wait_for(lambda: _job(server.base, job["id"])["attempts"] == wanted, timeout=JOB_TIMEOUT_S, what="the job taken again")
        assert _job(server.base, job["id"])["status"] == "running"
    finally:
        server.stop(signal.SIGKILL)


# --- distributed: PostgreSQL, procrastinate workers ------------------------------------------

@pytest.mark.postgres
@pytest.mark.parametrize("fresh_db_url", ["postgresql"], indirect=True)
def test_a_stopping_worker_finishes_its_job_and_does_not_queue_it_again(fresh_db_url, tmp_path):
    _migrate(fresh_db_url)
    log = tmp_path / "worker.log"
    server = Server(fresh_db_url, tmp_path)
    worker = Worker(fresh_db_url, tmp_path, log_path=log)
    with running(server):
        job = _submit(server.base, "test_slow", params={"seconds": 4.0, "steps": 40})
        _wait_computing(server.base, job["id"])
        worker.proc.send_signal(signal.SIGTERM)
        worker.proc.wait(timeout=60)
        done = _job(server.base, job["id"])
        assert (done["status"], done["attempts"]) == ("succeeded", 1)
        # its own stalled-task reaper had taken the task it was finishing for a dead worker's
        assert "goes back to the queue" not in log.read_text()


@pytest.mark.postgres
@pytest.mark.parametrize("fresh_db_url", ["postgresql"], indirect=True)
def test_a_worker_prepares_each_kind_once_before_it_forks_the_jobs(fresh_db_url, tmp_path):
    _migrate(fresh_db_url)
    server = Server(fresh_db_url, tmp_path)
    worker = Worker(fresh_db_url, tmp_path)
    with running(server, worker):
        _assert_prepared_once_in_the_worker(server.base)


@pytest.mark.postgres
@pytest.mark.parametrize("fresh_db_url", ["postgresql"], indirect=True)
def test_workers_share_the_queue_and_never_run_a_job_twice(fresh_db_url, tmp_path):
    _migrate(fresh_db_url)
    log = tmp_path / "exec.log"
    server = Server(fresh_db_url, tmp_path)
    workers = [Worker(fresh_db_url, tmp_path) for _ in range(2)]
    with running(server, *workers):
        rig = httpx.post(server.base + "/api/v1/rigs/presets/paper", timeout=60).json()
        ids = [_submit(server.base, "test_slow", params={"seconds": 0.3, "steps": 3, "log_path": str(log)})["id"] for _ in range(8)]
        ids.append(_submit(server.base, "modal_analysis", rig_id=rig["id"])["id"])
        pids = set()
        for j in ids:
            done = _wait_status(server.base, j)
            assert done["attempts"] == 1
            if done["kind"] == "test_slow":
                assert _executions(log, j) == 1
                pids.add(done["result"]["worker_pid"])
        assert len(pids) == 2  # both workers took jobs (each job in a process forked from its worker)


@pytest.mark.postgres
@pytest.mark.parametrize("fresh_db_url", ["postgresql"], indirect=True)
def test_a_worker_killed_mid_job_is_replaced_and_the_result_written_once(fresh_db_url, tmp_path):
    _migrate(fresh_db_url)
    log = tmp_path / "exec.log"
    server = Server(fresh_db_url, tmp_path)
    first = Worker(fresh_db_url, tmp_path)
    with running(server):
        job = _submit(server.base, "test_slow", params={"seconds": 3.0, "steps": 30, "log_path": str(log)})
        _wait_computing(server.base, job["id"])
        first.kill()  # SIGKILL: no goodbye, no heartbeat any more
        second = Worker(fresh_db_url, tmp_path)
        with running(second):
            done = _wait_status(server.base, job["id"])
        assert done["attempts"] == 2 and _executions(log, job["id"]) == 2
        engine = make_engine(fresh_db_url)
        with engine.connect() as conn:
            assert conn.execute(text("SELECT count(*) FROM jobs WHERE id = :i AND status = 'succeeded'"), {"i": job["id"]}).scalar() == 1
            states = conn.execute(text("SELECT status FROM procrastinate_jobs")).scalars().all()
        engine.dispose()
        assert states and all(s == "succeeded" for s in states)


@pytest.mark.postgres
@pytest.mark.parametrize("fresh_db_url", ["postgresql"], indirect=True)
def test_database_outage_gives_503_and_loses_nothing(fresh_db_url, tmp_path):
    _migrate(fresh_db_url)
    from sqlalchemy.engine import make_url

    real = make_url(fresh_db_url)
    proxy = TcpProxy(real.host, real.port)
    via_proxy = real.set(port=proxy.port).render_as_string(hide_password=False)
    server = Server(via_proxy, tmp_path)
    worker = Worker(via_proxy, tmp_path)
    try:
        with running(server, worker):
            ids = [_submit(server.base, "test_slow", params={"seconds": 0.5, "steps": 5})["id"] for _ in range(3)]
            proxy.cut()
            r = wait_for(lambda: (x := httpx.get(server.base + "/api/v1/jobs", timeout=10)).status_code == 503 and x, timeout=30, what="503")
            assert int(r.headers["Retry-After"]) > 0 and r.headers["content-type"].startswith("application/problem+json")
            assert httpx.get(server.base + "/api/v1/health", timeout=10).status_code == 503
            time.sleep(3.0)
            proxy.restore()
            wait_for(lambda: httpx.get(server.base + "/api/v1/health", timeout=10).status_code == 200, timeout=30, what="recovery")
            ids.append(_submit(server.base, "test_slow", params={"seconds": 0.2})["id"])
            for j in ids:
                _wait_status(server.base, j)
    finally:
        proxy.close()
