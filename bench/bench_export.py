"""Benchmark: a 10 M-sample channel out of a real ``ddfs serve`` (SQLite).

1. Streamed as Parquet (``GET /datasets/{id}/parquet``) against the same channel as CSV
   (``GET /datasets/{id}/csv``, the product's CSV writer), both read to the last byte by an
   httpx client. Goal: Parquet at least 5x faster.
2. ``ddfs.client.Client.channels`` (HTTP, an Arrow IPC stream by default, or Parquet, into a
   NumPy array) against reading the same channel's Parquet file from disk
   (``pyarrow.parquet.read_table`` then ``to_numpy``; the file is in the page cache, as a file
   just written or read twice is). Goal: within 1.5x.
3. Where the client's time goes: the server's read and decode of the stored channel (in this
   process, the same functions), the Arrow encoding, and the rest (HTTP both ways).

The channel is stored once (through the storage layer, as an upload stores it: encoded, with
its overview); the server runs with one HTTP process and no job workers. Each measurement is
repeated and alternated with its baseline; the best and the median are printed.

Run: ``flock -x /tmp/bench.lock .venv/bin/python bench/bench_export.py``
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np
import pyarrow.parquet as pq

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # tests.jobs.procs: the tests' way of starting a real server

from ddfs.client import Client  # noqa: E402
from ddfs.science.measurement import Measurement  # noqa: E402
from ddfs.storage import datasets as repo  # noqa: E402
from ddfs.storage.database import make_engine, make_session_factory, session_scope  # noqa: E402
from ddfs.storage.migrate import upgrade  # noqa: E402
from tests.jobs.procs import Server  # noqa: E402

SAMPLES = 10_000_000
REPEATS = 5
CSV_REPEATS = 2  # a CSV answer of 10 M rows takes seconds; two are enough to see its spread
GOAL_CSV_OVER_PARQUET = 5.0
GOAL_CLIENT_OVER_DISK = 1.5


def cpu_model() -> str:
    out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    return next((line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name")), "unknown CPU")


def _store(url: str) -> int:
    rng = np.random.default_rng(0)
    force = 100.0 * rng.standard_normal(SAMPLES)  # a noisy signal: the compressors gain little, as on the bench
    m = Measurement.from_arrays({"force": force}, units={"force": "N"}, sample_rate=10_000.0)
    engine = make_engine(url)
    upgrade(engine)
    with session_scope(make_session_factory(engine), write=True) as s:
        ds = repo.create(s, kind="sweep_sine", name="10 M samples", fmt="derived", original_filename="bench.csv", original=b"bench",
                         original_sha256=None, measurement=m, meta={})
        dataset_id = ds.id
    engine.dispose()
    return dataset_id


def _get(http: httpx.Client, url: str) -> int:
    n = 0
    with http.stream("GET", url) as r:
        r.raise_for_status()
        for piece in r.iter_raw(1 << 20):
            n += len(piece)
    return n


def _timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def _line(name: str, times: list[float]) -> str:
    return f"  {name:<44} best {min(times):7.3f} s   median {statistics.median(times):7.3f} s   ({len(times)} runs)"


def _server_side(url: str, dataset_id: int) -> tuple[list[float], list[float]]:
    """The server's own work for one channel read, timed here with the same functions."""
    from ddfs.export import columnar
    from ddfs.services.exports import dataset_info

    engine = make_engine(url)
    factory = make_session_factory(engine)
    store, encode = [], []
    for _ in range(REPEATS):
        with factory() as s:
            ds = repo.get_with_channels(s, dataset_id)
            t, columns = _timed(lambda: repo.load_channels(s, ds))
            store.append(t)
            info = dataset_info(repo.get(s, dataset_id))
        table = columnar.channels_table(columns, {"force": "N"}, metadata=info)
        encode.append(_timed(lambda: sum(len(p) for p in columnar.chunks(table, "arrow")))[0])
    engine.dispose()
    return store, encode


def main() -> None:
    print(f"CPU: {cpu_model()}; load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}")
    with tempfile.TemporaryDirectory(prefix="ddfs-bench-export-") as tmp:
        folder = Path(tmp)
        url = f"sqlite:///{folder / 'ddfs.db'}"
        dataset_id = _store(url)
        server = Server(url, folder, DDFS_SERVE_WORKERS="1", DDFS_JOB_WORKERS="0", DDFS_LOG_LEVEL="warning")
        try:
            base = f"{server.base}/api/v1/datasets/{dataset_id}"
            with httpx.Client(timeout=600) as http, Client(server.base, timeout=600) as lab:
                parquet_bytes = http.get(f"{base}/parquet").content  # warm: the server's first read of the blobs
                path = folder / "force.parquet"
                path.write_bytes(parquet_bytes)
                expected = pq.read_table(path).column("force").to_numpy()

                parquet, csv = [], []
                for k in range(REPEATS):
                    parquet.append(_timed(lambda: _get(http, f"{base}/parquet"))[0])
                    if k < CSV_REPEATS:
                        t, size = _timed(lambda: _get(http, f"{base}/csv"))
                        csv.append(t)
                        csv_size = size
                client, client_parquet, disk = [], [], []
                for _ in range(REPEATS):
                    t, arrays = _timed(lambda: lab.channels(dataset_id))
                    client.append(t)
                    assert np.array_equal(arrays["force"], expected)
                    t, arrays = _timed(lambda: lab.channels(dataset_id, wire="parquet"))
                    client_parquet.append(t)
                    assert np.array_equal(arrays["force"], expected)
                    disk.append(_timed(lambda: pq.read_table(path).column("force").to_numpy())[0])
            store, encode = _server_side(url, dataset_id)
        finally:
            server.stop()
    print(f"a {SAMPLES:,}-sample float64 channel; Parquet {len(parquet_bytes) / 1e6:.1f} MB, CSV {csv_size / 1e6:.1f} MB")
    print("1. streamed to an httpx client, read to the last byte")
    print(_line("GET .../parquet", parquet))
    print(_line("GET .../csv (baseline)", csv))
    ratio = min(csv) / min(parquet)
    print(f"  CSV / Parquet: {ratio:.1f}x (goal >= {GOAL_CSV_OVER_PARQUET:g}x): {'met' if ratio >= GOAL_CSV_OVER_PARQUET else 'NOT met'}")
    print("2. into a NumPy array")
    print(_line("Client.channels (HTTP, Arrow IPC)", client))
    print(_line("Client.channels(wire='parquet') (HTTP)", client_parquet))
    print(_line("pyarrow.parquet.read_table(file) (baseline)", disk))
    ratio = min(client) / min(disk)
    print(f"  client / disk: {ratio:.2f}x (goal <= {GOAL_CLIENT_OVER_DISK:g}x): {'met' if ratio <= GOAL_CLIENT_OVER_DISK else 'NOT met'}")
    print("3. the client's time, split")
    print(_line("store: read the blob and decode the channel", store))
    print(_line("encode: the Arrow IPC stream", encode))
    print(f"  the rest (HTTP, both ends): about {max(0.0, min(client) - min(store) - min(encode)):.3f} s")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
