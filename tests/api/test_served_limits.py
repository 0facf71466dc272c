"""The limits of a real ``ddfs serve`` (auth on, two HTTP processes, SQLite; loopback only),
probed the way a hostile or clumsy client would: each case bounded in count and time."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
import time
from dataclasses import dataclass

import h5py
import httpx
import numpy as np
import pytest

from tests.ingest.writers import write_mat73
from tests.jobs.procs import REPO, Server, ddfs_env, wait_for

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
    server = Server(url, data_dir, log_path=data_dir / "server.log", DDFS_AUTH="on", DDFS_JOB_WORKERS="1")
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


def _csv_rows(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text, newline="")))


def test_formula_cells_are_neutralised_in_every_csv(served):
    """Channel names a spreadsheet would run reach three CSVs: the dataset's, the job's table
    and the job's output dataset's."""
    hyperlink, total = '=HYPERLINK("http://x","y")', "@SUM(1+1)*cmd"
    t = np.arange(4000) / 1000.0
    u = np.sin(2 * np.pi * (5 + 20 * t) * t)
    rows = "".join(f"{a!r},{b!r},{0.5 * b!r},{0.25 * b!r}\n" for a, b in zip(t.tolist(), u.tolist()))
    text = f'time [s],u1 [N],"{hyperlink.replace(chr(34), chr(34) * 2)} [m]",{total} [m]\n' + rows
    meta = json.dumps({"inputs": ["u1"], "outputs": [hyperlink, total]})
    r = served.engineer.post("/api/v1/datasets", data={"kind": "sweep_sine", "meta": meta}, files={"file": ("sweep.csv", text.encode())})
    assert r.status_code == 201, r.text
    ds = r.json()
    assert _csv_rows(served.engineer.get(f"/api/v1/datasets/{ds['id']}/csv").text)[0][2:] == [f"'{hyperlink} [m]", f"'{total} [m]"]

    job = served.engineer.post("/api/v1/jobs", json={"kind": "frf_estimate", "dataset_ids": [ds["id"]], "params": {"segment_s": 0.5}})
    assert job.status_code == 202, job.text
    done = wait_for(lambda: (j := served.engineer.get(f"/api/v1/jobs/{job.json()['id']}").json())["status"] in ("succeeded", "failed") and j,
                    timeout=180, what="the frf_estimate job")
    assert done["status"] == "succeeded", done
    table = _csv_rows(served.engineer.get(f"/jobs/{done['id']}/tables/coherence.csv").text)
    assert [r[0] for r in table[1:]] == [f"'{hyperlink}", f"'{total}"]
    (out,) = done["output_dataset_ids"]
    header = _csv_rows(served.engineer.get(f"/api/v1/datasets/{out}/csv").text)[0]
    assert not [h for h in header if h.startswith(("=", "@", "+", "-"))], header
    assert any(h.startswith(f"'{hyperlink}") for h in header) and any(h.startswith(f"'{total}") for h in header), header
