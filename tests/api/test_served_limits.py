"""The limits of a real ``ddfs serve`` (auth on, two HTTP processes, SQLite; loopback only),
probed the way a hostile or clumsy client would: each case bounded in count and time."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import dataclass

import h5py
import httpx
import numpy as np
import pytest

from tests.ingest.writers import write_mat73
from tests.jobs.procs import REPO, Server, ddfs_env

pytestmark = pytest.mark.slow
PASSWORD = "served limits password"


@dataclass
class Served:
    server: Server
    engineer: httpx.Client  # signed in, with the CSRF header the pages send

    @property
    def base(self) -> str:
        return self.server.base


def _signed_in(base: str, name: str) -> httpx.Client:
    client = httpx.Client(base_url=base, timeout=30)
    r = client.post("/api/v1/auth/login", json={"name": name, "password": PASSWORD})
    assert r.status_code == 200, r.text
    client.headers["X-CSRF-Token"] = client.cookies["ddfs_csrf"]
    return client


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    data_dir = tmp_path_factory.mktemp("served-limits")
    url = f"sqlite:///{data_dir / 'ddfs.db'}"
    env = ddfs_env(url, data_dir, DDFS_PASSWORD=PASSWORD)
    for name, role in (("erin", "engineer"), ("vic", "viewer")):
        subprocess.run([sys.executable, "-m", "ddfs.cli", "user", "add", name, "--role", role], env=env, cwd=REPO,
                       check=True, capture_output=True, timeout=120)
    server = Server(url, data_dir, log_path=data_dir / "server.log", DDFS_AUTH="on", DDFS_JOB_WORKERS="0")
    engineer = _signed_in(server.base, "erin")
    try:
        yield Served(server, engineer)
    finally:
        engineer.close()
        server.stop()


def test_a_small_v73_file_declaring_150_million_characters_is_refused(served, tmp_path):
    path = tmp_path / "notes.mat"
    t = np.arange(200) * 1e-3
    write_mat73(path, {"time": t, "force": np.sin(t), "acc": np.cos(t)})
    with h5py.File(path, "a") as fh:  # a char that was never written: gzip chunks of one fill value
        ds = fh.create_dataset("notes", shape=(1, 150_000_000), dtype="u2", chunks=(1, 1 << 20), compression="gzip",
                               fillvalue=ord("a"))
        ds.attrs["MATLAB_class"] = np.bytes_("char")
    assert path.stat().st_size < 10_000
    started = time.monotonic()
    r = served.engineer.post("/api/v1/datasets", data={"kind": "hammer"}, files={"file": ("notes.mat", path.read_bytes())})
    elapsed = time.monotonic() - started
    assert r.status_code == 413, r.text
    assert "declares 150000000 characters of text" in r.json()["detail"] and "DDFS_MAX_META_KB" in r.json()["detail"]
    assert served.engineer.get("/api/v1/datasets").json()["total"] == 0
    print(f"v7.3 file of {path.stat().st_size} B declaring 150 M characters: {r.status_code} in {elapsed:.2f} s")
