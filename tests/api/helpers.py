"""Small builders shared by the API tests."""

from __future__ import annotations

import io

import numpy as np
from sqlalchemy import func, select

from ddfs.storage.models import Blob, Dataset, DatasetChannel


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


def upload(client, content: bytes, *, filename="run.csv", kind="sweep_sine", **form):
    data = {"kind": kind, **{k: v for k, v in form.items() if v is not None}}
    return client.post("/api/v1/datasets", data=data, files={"file": (filename, content, "application/octet-stream")})


def store_counts(session) -> dict[str, int]:
    return {
        "datasets": session.scalar(select(func.count()).select_from(Dataset)),
        "channels": session.scalar(select(func.count()).select_from(DatasetChannel)),
        "blobs": session.scalar(select(func.count()).select_from(Blob)),
    }
