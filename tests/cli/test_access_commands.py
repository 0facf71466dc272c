"""``ddfs user`` and ``ddfs token`` as an admin runs them, and ``ddfs serve`` refusing to serve
other machines without access control."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from fastapi.testclient import TestClient

from ddfs.settings import Settings
from tests.cli.test_commands import BOTH, ddfs
from tests.conftest import TEST_HOSTS


@pytest.mark.parametrize("fresh_db_url", BOTH, indirect=True)
def test_user_and_token_lifecycle(fresh_db_url, tmp_path, monkeypatch):
    monkeypatch.setenv("DDFS_PASSWORD", "bench password 1")
    out = ddfs("user", "add", "mia", "--role", "engineer", url=fresh_db_url, data_dir=tmp_path)
    assert "user mia (engineer) added" in out.stdout
    again = ddfs("user", "add", "mia", "--role", "admin", url=fresh_db_url, data_dir=tmp_path, check=False)
    assert again.returncode != 0 and "exists already" in again.stderr
    bad = ddfs("user", "add", "bob", "--role", "chief", url=fresh_db_url, data_dir=tmp_path, check=False)
    assert bad.returncode == 2 and "invalid choice" in bad.stderr

    created = ddfs("token", "create", "mia", "--scope", "write", "--label", "nightly", url=fresh_db_url, data_dir=tmp_path)
    token = created.stdout.strip().splitlines()[-1]
    assert token.startswith("ddfs_") and " " not in token
    token_id = int(created.stdout.split()[1])

    from ddfs.app import create_app

    app = create_app(Settings(database_url=fresh_db_url, data_dir=tmp_path, job_workers=0, auth="on", allowed_hosts=TEST_HOSTS))
    with TestClient(app, headers={"Authorization": f"Bearer {token}"}) as c:
        assert c.post("/api/v1/rigs/presets/paper").status_code == 201
        assert c.get("/api/v1/auth/me").json()["name"] == "mia"
        ddfs("token", "revoke", str(token_id), url=fresh_db_url, data_dir=tmp_path)
        assert c.get("/api/v1/rigs").status_code == 401
    app.state.engine.dispose()


def test_password_asked_for_when_not_in_the_environment(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "DDFS_PASSWORD"}
    env.update(DDFS_DATABASE_URL=f"sqlite:///{tmp_path / 'a.db'}", DDFS_DATA_DIR=str(tmp_path))
    r = subprocess.run([sys.executable, "-m", "ddfs.cli", "user", "add", "x", "--role", "viewer"], env=env,
                       stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "DDFS_PASSWORD" in r.stderr


@pytest.mark.parametrize("host", ["0.0.0.0", "192.0.2.10", "lab-server"])
def test_serve_refuses_other_machines_without_auth(tmp_path, host):
    env = dict(os.environ, DDFS_DATABASE_URL=f"sqlite:///{tmp_path / 'a.db'}", DDFS_DATA_DIR=str(tmp_path), DDFS_AUTH="off")
    r = subprocess.run([sys.executable, "-m", "ddfs.cli", "serve", "--host", host, "--port", "9"], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "DDFS_AUTH=on" in r.stderr and "ddfs user add" in r.stderr
    assert not (tmp_path / "a.db").exists()  # refused before touching anything
