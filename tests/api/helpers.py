"""The one set of helpers the API, job and round-trip tests share: build a CSV, upload it,
run a job to its end through the real runner."""

from __future__ import annotations

import io

import numpy as np
from sqlalchemy import func, select

from ddfs.jobs.runner import execute_job
from ddfs.storage.models import Blob, Dataset, DatasetChannel


def csv_bytes(columns: dict[str, np.ndarray], header: list[str] | None = None) -> bytes:
    """Columns as CSV with a header row (the column names, or ``header``), full precision."""
    buf = io.StringIO()
    buf.write(",".join(header or columns) + "\n")
    np.savetxt(buf, np.column_stack(list(columns.values())), delimiter=",", fmt="%.17g")
    return buf.getvalue().encode()


def sweep_csv(n: int = 2000, fs: float = 1000.0, seed: int = 0) -> tuple[bytes, dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    cols = {
        "time": t,
        "u1": np.sin(2 * np.pi * (5 + 20 * t) * t),
        "y1": rng.normal(0, 1e-6, n),
        "y2": rng.normal(0, 1e-6, n),
    }
    buf = io.StringIO()
    buf.write("time [s],u1 [V],y1 [m],y2 [m]\n")
    np.savetxt(buf, np.column_stack(list(cols.values())), delimiter=",", fmt="%.17g")
    return buf.getvalue().encode(), cols


def multipart_around(boundary: str, fields: dict[str, str], *, filename: str = "run.csv") -> tuple[bytes, bytes]:
    """A multipart upload body's bytes before a CSV file's content (the ``fields``, then the
    file part's headers) and after it, for tests that send a body piece by piece."""
    head = b"".join(f'--{boundary}\r\nContent-Disposition: form-data; name="{k}"\r\n\r\n{v}\r\n'.encode() for k, v in fields.items())
    head += (f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="{filename}"\r\n'
             "Content-Type: text/csv\r\n\r\n").encode()
    return head, f"\r\n--{boundary}--\r\n".encode()


def upload(client, content: bytes, *, filename="run.csv", kind="sweep_sine", **form):
    data = {"kind": kind, **{k: v for k, v in form.items() if v is not None}}
    return client.post("/api/v1/datasets", data=data, files={"file": (filename, content, "application/octet-stream")})


def upload_ok(client, content: bytes, *, kind: str, filename: str = "data.csv", **form) -> dict:
    """Upload and expect 201; the stored dataset."""
    r = upload(client, content, filename=filename, kind=kind, **form)
    assert r.status_code == 201, r.text
    return r.json()


def run_job(client, factory, kind: str, *, dataset_ids=(), rig_id: int | None = None, params: dict | None = None) -> dict:
    """Submit a job through the API, run it with the real runner in this process, expect
    success; the job as the API returns it."""
    r = client.post("/api/v1/jobs", json={"kind": kind, "dataset_ids": list(dataset_ids), "rig_id": rig_id, "params": params or {}})
    assert r.status_code == 202, r.text
    execute_job(factory, r.json()["id"], worker_id="test", heartbeat_s=None)
    job = client.get(f"/api/v1/jobs/{r.json()['id']}").json()
    assert job["status"] == "succeeded", job["error"] or job
    return job


def store_counts(session) -> dict[str, int]:
    return {
        "datasets": session.scalar(select(func.count()).select_from(Dataset)),
        "channels": session.scalar(select(func.count()).select_from(DatasetChannel)),
        "blobs": session.scalar(select(func.count()).select_from(Blob)),
    }


def accel_cycles(fs: float = 2000.0, duration_s: float = 6.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trapezoidal velocity cycles of an accel_run: +-2 m/s^2 phases of 0.5 s with cruise between.
    Returns time (s), acceleration (m/s^2) and velocity (m/s)."""
    t = np.arange(0, duration_s, 1 / fs)
    a = np.zeros_like(t)
    for k, t0 in enumerate(np.arange(0.2, duration_s, 1.5)):
        sign = 1 if k % 2 == 0 else -1
        a[(t >= t0) & (t < t0 + 0.5)] = 2.0 * sign
        a[(t >= t0 + 0.75) & (t < t0 + 1.25)] = -2.0 * sign
    return t, a, np.cumsum(a) / fs
