"""A busy SQLite database (another process holding its write lock) gives 503 with ``Retry-After``
on every write path, never a 500; a read with a bearer token is served, its token's last-used
time skipped rather than waited for. With a real ``ddfs serve`` (auth on) and a real lock."""

from __future__ import annotations

import sqlite3

import httpx
import pytest

from tests.api.helpers import sweep_csv
from tests.jobs.procs import PASSWORD, Server, admin_token, running

pytestmark = pytest.mark.slow
META = '{"inputs": ["u1"], "outputs": ["y1", "y2"]}'


def _writes(base: str, token: str, dataset_id: int) -> dict[str, httpx.Response]:
    auth = {"Authorization": f"Bearer {token}"}
    content, _ = sweep_csv(n=200)
    return {
        "patch": httpx.patch(f"{base}/api/v1/datasets/{dataset_id}", json={"name": "renamed"}, headers=auth, timeout=60),
        "sign-in": httpx.post(f"{base}/api/v1/auth/login", json={"name": "ada", "password": PASSWORD}, timeout=60),
        "upload": httpx.post(f"{base}/api/v1/datasets", data={"kind": "sweep_sine", "meta": META}, files={"file": ("b.csv", content)},
                             headers=auth, timeout=60),
        "job": httpx.post(f"{base}/api/v1/jobs", json={"kind": "test_slow", "params": {"seconds": 0}}, headers=auth, timeout=60),
    }


def test_writes_to_a_busy_database_are_503_with_retry_after_and_token_reads_are_served(tmp_path):
    path = tmp_path / "ddfs.db"
    url = f"sqlite:///{path}"
    token = admin_token(url, tmp_path)
    server = Server(url, tmp_path, DDFS_AUTH="on", DDFS_SQLITE_BUSY_TIMEOUT_S="1", DDFS_JOB_WORKERS="0")
    with running(server):
        auth = {"Authorization": f"Bearer {token}"}
        content, _ = sweep_csv(n=200)
        ds = httpx.post(f"{server.base}/api/v1/datasets", data={"kind": "sweep_sine", "meta": META},
                        files={"file": ("a.csv", content)}, headers=auth, timeout=60).json()
        # a second token, not used yet: its first use is due a last-used write
        second = httpx.post(f"{server.base}/api/v1/tokens", json={"scope": "write", "label": "fresh"}, headers=auth, timeout=60).json()
        holder = sqlite3.connect(path, isolation_level=None)
        holder.execute("BEGIN IMMEDIATE")  # another process's writer, holding the lock
        try:
            read = httpx.get(f"{server.base}/api/v1/datasets/{ds['id']}", headers={"Authorization": f"Bearer {second['token']}"},
                             timeout=60)
            assert read.status_code == 200, read.text
            for what, r in _writes(server.base, token, ds["id"]).items():
                assert r.status_code == 503, (what, r.status_code, r.text)
                assert int(r.headers["Retry-After"]) > 0 and r.headers["content-type"].startswith("application/problem+json"), what
        finally:
            holder.execute("ROLLBACK")
            holder.close()
        for what, r in _writes(server.base, token, ds["id"]).items():
            assert r.status_code in (200, 201, 202), (what, r.status_code, r.text)
        assert httpx.get(f"{server.base}/api/v1/datasets/{ds['id']}", headers={"Authorization": f"Bearer {second['token']}"},
                         timeout=60).status_code == 200
        tokens = httpx.get(f"{server.base}/api/v1/tokens", headers=auth, timeout=60).json()
        # the skipped last-used time was written at the next use
        assert {t["id"]: t["last_used_at"] for t in tokens}[second["id"]] is not None
