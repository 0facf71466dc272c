"""Job engine benchmark (issue 5): PostgreSQL, a real `ddfs serve` and 2 `ddfs worker`
processes; 200 small jobs (a modal analysis of the paper rig each).

Prints jobs per second end to end (first submission to last result), the p50/p99 latency of
GET /api/v1/jobs/{id} while the jobs run versus on the idle server, and whether every job
finished exactly once. Goal: p99 under load within 3x of idle, no job lost.

    python bench/bench_jobs.py [--jobs 200] [--workers 2] [--probes 300]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
import uuid
from pathlib import Path

import httpx
import psycopg

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from ddfs.storage.database import make_engine  # noqa: E402
from ddfs.storage.migrate import upgrade  # noqa: E402
from tests.jobs.procs import Server, Worker  # noqa: E402

ADMIN = "postgresql://postgres@127.0.0.1:5432/postgres"


def latencies(client: httpx.Client, url: str, n: int, stop: threading.Event | None = None) -> list[float]:
    out = []
    for _ in range(n):
        if stop is not None and stop.is_set():
            break
        t0 = time.perf_counter()
        r = client.get(url)
        out.append(time.perf_counter() - t0)
        assert r.status_code == 200, r.text
    return out


def pct(values: list[float], q: float) -> float:
    return statistics.quantiles(values, n=100, method="inclusive")[int(q) - 1] if len(values) > 1 else values[0]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--probes", type=int, default=300)
    args = ap.parse_args()

    name = f"ddfs_bench_{uuid.uuid4().hex[:8]}"
    with psycopg.connect(ADMIN, autocommit=True) as c:
        c.execute(f'CREATE DATABASE "{name}"')
    url = f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}"
    tmp = Path("/tmp") / name
    try:
        engine = make_engine(url)
        upgrade(engine)
        engine.dispose()
        server = Server(url, tmp, DDFS_HEARTBEAT_S="5")
        workers = [Worker(url, tmp, DDFS_HEARTBEAT_S="5") for _ in range(args.workers)]
        try:
            with httpx.Client(base_url=server.base, timeout=30) as client:
                rig = client.post("/api/v1/rigs/presets/paper").json()
                probe = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"]}).json()
                while client.get(f"/api/v1/jobs/{probe['id']}").json()["status"] != "succeeded":
                    time.sleep(0.1)  # workers are up and warm
                probe_url = f"/api/v1/jobs/{probe['id']}"
                idle = latencies(client, probe_url, args.probes)

                t0 = time.perf_counter()
                ids = [client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"], "params": {"Z_g": 0.3 * i / args.jobs}}).json()["id"]
                       for i in range(args.jobs)]
                submitted = time.perf_counter() - t0
                stop = threading.Event()
                loaded: list[float] = []
                prober = threading.Thread(target=lambda: loaded.extend(latencies(httpx.Client(base_url=server.base, timeout=30), probe_url, 10**6, stop)))
                prober.start()
                deadline = time.monotonic() + 600
                while time.monotonic() < deadline:
                    page = client.get("/api/v1/jobs", params={"status": "succeeded", "limit": 1}).json()
                    if page["total"] >= args.jobs + 1:
                        break
                    time.sleep(0.2)
                elapsed = time.perf_counter() - t0
                stop.set()
                prober.join()
                statuses = [client.get(f"/api/v1/jobs/{j}").json() for j in ids]
        finally:
            for w in workers:
                w.stop()
            server.stop()
        with psycopg.connect(url.replace("+psycopg", "")) as c:
            doubled = c.execute("SELECT count(*) FROM jobs WHERE attempts <> 1").fetchone()[0]
    finally:
        with psycopg.connect(ADMIN, autocommit=True) as c:
            c.execute(f"SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname = '{name}'")
            c.execute(f'DROP DATABASE IF EXISTS "{name}"')

    done = sum(s["status"] == "succeeded" for s in statuses)
    p50_i, p99_i = pct(idle, 50), pct(idle, 99)
    p50_l, p99_l = pct(loaded, 50), pct(loaded, 99)
    print(f"jobs: {args.jobs} modal analyses, {args.workers} workers; submitted in {submitted:.2f} s; all done after {elapsed:.2f} s")
    print(f"throughput          : {args.jobs / elapsed:.1f} jobs/s end to end")
    print(f"GET /jobs/{{id}} idle : p50 {1e3 * p50_i:.1f} ms, p99 {1e3 * p99_i:.1f} ms ({len(idle)} requests)")
    print(f"GET /jobs/{{id}} load : p50 {1e3 * p50_l:.1f} ms, p99 {1e3 * p99_l:.1f} ms ({len(loaded)} requests)")
    print(f"p99 ratio load/idle : {p99_l / p99_i:.2f}  (goal <= 3)")
    print(f"succeeded: {done}/{args.jobs}; lost: {args.jobs - done}; claimed more than once: {doubled}")
    return 0 if done == args.jobs else 1


if __name__ == "__main__":
    sys.exit(main())
