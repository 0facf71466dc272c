"""``ddfs serve`` with several HTTP processes, as real processes: one dispatcher, workers that
are replaced when they die and end with the server, and a server killed mid-upload."""

from __future__ import annotations

import os
import signal
import sqlite3
import threading
from pathlib import Path

import httpx
import pytest

from tests.api.helpers import multipart_around
from tests.jobs.procs import Server, cmdline, running, wait_for
from tests.jobs.test_engines import _alive, _children

pytestmark = pytest.mark.slow
EXIT_TIMEOUT_S = 15.0


def _http_workers(server: Server) -> set[int]:
    """The server's spawned children (with DDFS_JOB_WORKERS=0 these are its HTTP processes)."""
    return {p for p in _children(server.proc.pid) if "spawn_main" in cmdline(p)}


def _job_wake_sockets(pid: int) -> int:
    """How many job dispatchers of server ``pid`` listen for wake-ups (abstract unix sockets)."""
    return Path("/proc/net/unix").read_text().count(f"@ddfs-jobs-{pid}\n")


def test_a_dead_http_process_is_replaced_and_a_killed_server_leaves_none_behind(tmp_path):
    url = f"sqlite:///{tmp_path / 'ddfs.db'}"
    server = Server(url, tmp_path, DDFS_JOB_WORKERS="0")
    try:
        workers = wait_for(lambda: w if len(w := _http_workers(server)) == 2 else None, timeout=60, what="two HTTP processes")
        victim = min(workers)
        os.kill(victim, signal.SIGKILL)  # the OOM killer, say
        wait_for(lambda: len(w := _http_workers(server)) == 2 and victim not in w, timeout=60, what="the dead HTTP process replaced")
        wait_for(lambda: httpx.get(server.base + "/api/v1/health", timeout=5).status_code == 200, timeout=120, what="health")
        workers = _http_workers(server)
        # SIGKILL to the server's pid alone: it cannot stop its workers, the kernel does.
        server.proc.send_signal(signal.SIGKILL)
        server.proc.wait(timeout=30)
        wait_for(lambda: not any(_alive(p) for p in workers), timeout=EXIT_TIMEOUT_S, what="the HTTP processes to exit")
    finally:
        server.stop(signal.SIGKILL)
    # None of them kept the port: the next server takes it.
    again = Server(url, tmp_path, port=server.port, DDFS_JOB_WORKERS="0")
    with running(again):
        assert httpx.get(again.base + "/api/v1/health", timeout=10).json()["status"] == "ok"


def test_one_job_dispatcher_whatever_the_number_of_http_processes(tmp_path):
    url = f"sqlite:///{tmp_path / 'ddfs.db'}"
    server = Server(url, tmp_path, DDFS_SERVE_WORKERS="2")
    with running(server):
        assert _job_wake_sockets(server.proc.pid) == 1
        # Jobs queued through either HTTP process (a new connection each) all run, once.
        ids = []
        for _ in range(4):
            r = httpx.post(server.base + "/api/v1/jobs", json={"kind": "test_slow", "params": {"seconds": 0.1, "log_path": str(tmp_path / "exec.log")}},
                           timeout=30)
            assert r.status_code == 202, r.text
            ids.append(r.json()["id"])
        for job_id in ids:
            wait_for(lambda: httpx.get(f"{server.base}/api/v1/jobs/{job_id}", timeout=10).json()["status"] == "succeeded",
                     timeout=120, what=f"job {job_id}")
        runs = [line.split()[1] for line in (tmp_path / "exec.log").read_text().splitlines()]
        assert sorted(runs) == sorted(str(i) for i in ids)


def _multipart_upload(boundary: str, rows: int, sent: list[int]):
    """A multipart body sent slowly (one block of rows at a time), counting the bytes out."""
    head, tail = multipart_around(boundary, {"kind": "sweep_sine", "meta": '{"inputs": ["u1"], "outputs": ["y1"]}'}, filename="cut.csv")
    head += b"time [s],u1 [V],y1 [m]\n"
    yield head
    sent[0] += len(head)
    block = 10_000
    for start in range(0, rows, block):
        chunk = "".join(f"{i / 1000:.3f},{(i % 7) * 0.1:.1f},{(i % 5) * 1e-6:.1e}\n" for i in range(start, start + block)).encode()
        yield chunk
        sent[0] += len(chunk)
        threading.Event().wait(0.05)
    yield tail


def test_a_server_killed_mid_upload_stores_nothing_and_its_spool_is_swept(tmp_path):
    url = f"sqlite:///{tmp_path / 'ddfs.db'}"
    server = Server(url, tmp_path, DDFS_JOB_WORKERS="0")
    spool = tmp_path / "tmp"
    sent, outcome = [0], {}
    boundary = "ddfs-cut-upload"

    def upload() -> None:
        try:
            r = httpx.post(server.base + "/api/v1/datasets", content=_multipart_upload(boundary, 2_000_000, sent),
                           headers={"Content-Type": f"multipart/form-data; boundary={boundary}"}, timeout=120)
            outcome["status"] = r.status_code
        except httpx.HTTPError as exc:
            outcome["error"] = type(exc).__name__

    try:
        client = threading.Thread(target=upload)
        client.start()
        # Mid-upload: part of the body is out and the receiving process has spooled some of it.
        wait_for(lambda: sent[0] > 2_000_000 and list(spool.glob("upload-*")), timeout=120, what="the upload under way")
        workers = _http_workers(server)
        server.proc.send_signal(signal.SIGKILL)
        server.proc.wait(timeout=30)
        client.join(timeout=120)
        assert "error" in outcome, outcome  # the client heard the connection drop, never a 201
        wait_for(lambda: not any(_alive(p) for p in workers), timeout=EXIT_TIMEOUT_S, what="the HTTP processes to exit")
        assert list(spool.glob("upload-*"))  # what the dead process left
    finally:
        server.stop(signal.SIGKILL)

    with sqlite3.connect(tmp_path / "ddfs.db") as db:
        assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        assert db.execute("SELECT count(*) FROM datasets").fetchone() == (0,)
    again = Server(url, tmp_path, DDFS_JOB_WORKERS="0")
    with running(again):
        assert not list(spool.glob("upload-*"))  # swept at start-up, before any worker serves
        assert httpx.get(again.base + "/api/v1/datasets", timeout=10).json()["total"] == 0
