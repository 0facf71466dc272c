"""Upload benchmark (issues 2 and 14): a 100 MB, 8-channel sweep-sine CSV through the API into
the store, against a bare ``pandas.read_csv`` of the same file, in one run.

Goal (issue 14, with the parse isolated in a child process bounded in memory and time): the
whole upload takes at most 3.5x the bare parse; the server's peak memory stays under 4x the
file size. (Issue 2 asked for 2x, below the work a store that keeps the originals must do on
2 cores.) The server is a real ``ddfs serve`` process (uvicorn) on a fresh database;
its peak resident memory is read from /proc (VmHWM) after the upload, minus its size at rest,
for each of its processes (the supervisor and its HTTP workers, the job pool, the parse fork
server, which are processes of their own since ``ddfs serve --workers``), and the largest of
those is printed. A parse child has exited when the upload is answered: its memory is bounded by
``DDFS_PARSE_MEMORY_MB``, not measured here.

    python bench/bench_upload.py [--mb 100] [--database sqlite|postgresql] [--repeat 3] [--client httpx|curl|both]

The server's CPU seconds per upload are printed by role (from /proc: the HTTP workers' event
loops and their other threads, the parse children, the supervisor) beside ``pandas.read_csv``'s
own CPU, which inflate less than wall times on a shared machine.

Every upload sends new bytes (the table under a comment line naming the upload), since
identical bytes are stored once and would skip the store. Two clients are timed: httpx, as a lab script in
Python uploads, and curl, which sends faster, so that its time is mostly the server's.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import httpx
import numpy as np
import pandas as pd

FS = 10_000.0
N_CHANNELS = 8
#: Upload time over the bare parse (issue 14).
GOAL_RATIO = 3.5


def write_csv(path: Path, target_mb: float, seed: int = 0) -> int:
    """A sweep-sine record: time + 8 channels, written in chunks, ~target_mb on disk."""
    rng = np.random.default_rng(seed)
    names = ["u1", "u2"] + [f"y{i}" for i in range(1, N_CHANNELS - 1)]
    header = "time [s]," + ",".join(f"{n} [{'V' if n.startswith('u') else 'm'}]" for n in names) + "\n"
    target = target_mb * 1e6
    rows = 10**9  # until the file reaches the target size
    with path.open("w") as f:
        f.write(header)
        chunk = 100_000
        for start in range(0, rows, chunk):
            if f.tell() >= target:
                rows = start
                break
            n = min(chunk, rows - start)
            t = (start + np.arange(n)) / FS
            phase = 2 * np.pi * (1 * t + 0.5 * 99 * t**2 / (rows / FS))
            block = np.empty((n, N_CHANNELS + 1))
            block[:, 0] = t
            block[:, 1] = np.sin(phase)
            block[:, 2] = rng.normal(0, 0.3, n)
            for j in range(3, N_CHANNELS + 1):
                block[:, j] = 1e-5 * np.sin(phase - j) + rng.normal(0, 1e-7, n)
            np.savetxt(f, block, delimiter=",", fmt="%.12g")
    return rows


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def vm(pid: int, key: str) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024
    raise KeyError(key)


def process_tree(pid: int) -> list[int]:
    """``pid`` and all its descendants alive now (from /proc/<pid>/task/*/children)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        for task in Path(f"/proc/{p}/task").glob("*"):
            try:
                todo += [int(c) for c in (task / "children").read_text().split()]
            except OSError:
                pass
    return out


def vm_tree(pid: int, key: str) -> dict[int, int]:
    """``vm(p, key)`` for every process of the tree rooted at ``pid`` that is still there."""
    out = {}
    for p in process_tree(pid):
        try:
            out[p] = vm(p, key)
        except (OSError, KeyError):
            pass
    return out


TICKS = os.sysconf("SC_CLK_TCK")


def _cpu_fields(stat_path: Path) -> tuple[int, int]:
    """(utime + stime, cutime + cstime) in clock ticks, from a /proc stat file."""
    text = stat_path.read_text()
    f = text[text.rindex(")") + 2:].split()
    return int(f[11]) + int(f[12]), int(f[13]) + int(f[14])


def cpu_by_role(pid: int) -> dict[str, float]:
    """CPU seconds so far of the server tree rooted at ``pid``, by role: the supervisor, each HTTP
    worker's event loop (its main thread) and its other threads (hashing and writing the spool,
    the store), and the parse children (reaped by their fork server, so counted as its children)."""
    out = dict.fromkeys(("supervisor", "event loop", "worker threads", "parse children"), 0.0)
    for p in process_tree(pid):
        try:
            cmd = Path(f"/proc/{p}/cmdline").read_bytes()
            own, reaped = _cpu_fields(Path(f"/proc/{p}/stat"))
            if p == pid:
                out["supervisor"] += own / TICKS
            elif b"multiprocessing.forkserver" in cmd:
                out["parse children"] += (own + reaped) / TICKS  # the fork server itself does next to nothing
            elif b"multiprocessing.spawn" in cmd:
                for task in Path(f"/proc/{p}/task").iterdir():
                    out["event loop" if int(task.name) == p else "worker threads"] += _cpu_fields(task / "stat")[0] / TICKS
        except OSError:
            pass
    return out


def database_url(kind: str, tmp: Path) -> tuple[str, callable]:
    if kind == "sqlite":
        return f"sqlite:///{tmp / 'bench.db'}", lambda: None
    import psycopg

    name = f"ddfs_bench_{uuid.uuid4().hex[:8]}"
    with psycopg.connect("postgresql://postgres@127.0.0.1:5432/postgres", autocommit=True) as c:
        c.execute(f'CREATE DATABASE "{name}"')

    def drop():
        with psycopg.connect("postgresql://postgres@127.0.0.1:5432/postgres", autocommit=True) as c:
            c.execute(f"SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname='{name}'")
            c.execute(f'DROP DATABASE IF EXISTS "{name}"')

    return f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}", drop


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mb", type=float, default=100.0)
    ap.add_argument("--database", choices=["sqlite", "postgresql"], default="sqlite")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--client", choices=["httpx", "curl", "both"], default="both")
    ap.add_argument("--pause", type=float, default=3.0, help="seconds between uploads")
    args = ap.parse_args()
    clients = ["httpx", "curl"] if args.client == "both" else [args.client]
    if "curl" in clients and shutil.which("curl") is None:
        print("curl is not installed: timing httpx only")
        clients = ["httpx"]

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        csv = tmp / "sweep.csv"
        rows = write_csv(csv, args.mb)
        size = csv.stat().st_size
        print(f"file: {size / 1e6:.1f} MB, {rows} rows x {N_CHANNELS + 1} columns")

        parse_times, parse_cpu = [], []
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            pd.read_csv(csv)
            parse_times.append(time.perf_counter() - t0)
            parse_cpu.append(time.process_time() - c0)
        parse = min(parse_times)

        url, drop = database_url(args.database, tmp)
        port = free_port()
        env = dict(os.environ, DDFS_DATABASE_URL=url, DDFS_DATA_DIR=str(tmp / "data"), DDFS_MAX_UPLOAD_MB="1024", DDFS_LOG_LEVEL="warning")
        server = subprocess.Popen([sys.executable, "-m", "ddfs.cli", "serve", "--port", str(port)], env=env)
        try:
            base = f"http://127.0.0.1:{port}"
            for _ in range(200):
                try:
                    if httpx.get(base + "/api/v1/health", timeout=1).status_code == 200:
                        break
                except httpx.HTTPError:
                    time.sleep(0.1)
            rest = vm_tree(server.pid, "VmRSS")
            upload_times: dict[str, list[float]] = {c: [] for c in clients}
            upload_cpu: dict[str, list[dict[str, float]]] = {c: [] for c in clients}
            meta = json.dumps({"inputs": ["u1", "u2"], "outputs": [f"y{i}" for i in range(1, N_CHANNELS - 1)]})
            fields = {"kind": "sweep_sine", "meta": meta}
            n_upload, sent = 0, set()
            sending = tmp / "upload.csv"
            with httpx.Client(timeout=600) as client:
                for i in range(args.repeat):
                    for who in clients:
                        # new bytes each time (identical bytes are stored once): the same table
                        # under a comment line naming the upload, which the CSV reader skips
                        with csv.open("rb") as src, sending.open("wb") as dst:
                            dst.write(f"# bench upload {n_upload}\n".encode())
                            shutil.copyfileobj(src, dst, 1 << 20)
                        digest = hashlib.sha256(sending.read_bytes()).hexdigest()
                        if digest in sent:
                            raise SystemExit("bench_upload: would send the same bytes twice")
                        sent.add(digest)
                        n_upload += 1
                        name = f"bench {who} {i}"
                        # one upload at a time, after the server's background work on the last
                        # (the SQLite WAL checkpoint runs every 2 s) is done
                        time.sleep(args.pause)
                        cpu_before = cpu_by_role(server.pid)
                        if who == "httpx":
                            with sending.open("rb") as f:
                                t0 = time.perf_counter()
                                r = client.post(base + "/api/v1/datasets", data=dict(fields, name=name),
                                                files={"file": ("sweep.csv", f, "text/csv")})
                                upload_times[who].append(time.perf_counter() - t0)
                            status, body = r.status_code, r.text
                        else:
                            cmd = ["curl", "-s", "-o", str(tmp / "reply.json"), "-w", "%{http_code}",
                                   "-F", f"file=@{sending};filename=sweep.csv;type=text/csv", "-F", f"name={name}"]
                            for k, v in fields.items():
                                cmd += ["--form-string", f"{k}={v}"]
                            t0 = time.perf_counter()
                            out = subprocess.run(cmd + [base + "/api/v1/datasets"], capture_output=True, text=True)
                            upload_times[who].append(time.perf_counter() - t0)
                            status, body = int(out.stdout or 0), (tmp / "reply.json").read_text()
                        if status != 201:
                            print(status, body[:500])
                            return 1
                        time.sleep(0.3)  # the fork server reaps the parse child
                        cpu_after = cpu_by_role(server.pid)
                        upload_cpu[who].append({k: cpu_after[k] - cpu_before[k] for k in cpu_after})
            peak = vm_tree(server.pid, "VmHWM")
        finally:
            server.terminate()
            server.wait(timeout=30)
            drop()

    # a process started after the rest reading (a parse child) counts from nothing
    growth = max(v - rest.get(p, 0) for p, v in peak.items())
    mem_ratio = growth / size
    print(f"pandas.read_csv alone : {parse:.2f} s (best of {args.repeat})")
    for who, times in upload_times.items():
        upload = min(times)
        print(f"upload through the API with {who:5s}: {upload:.2f} s (best of {args.repeat}; all: "
              f"{', '.join(f'{t:.2f}' for t in times)}) on {args.database}; ratio upload/parse {upload / parse:.2f} (goal <= {GOAL_RATIO})")
    print(f"pandas.read_csv CPU   : {min(parse_cpu):.2f} s (its threads; best of {args.repeat})")
    for who, runs in upload_cpu.items():
        best = min(runs, key=lambda r: sum(r.values()))
        print(f"server CPU per upload with {who:5s} (the least of {len(runs)}): "
              + ", ".join(f"{k} {v:.2f} s" for k, v in best.items()) + f"; all {sum(best.values()):.2f} s = {sum(best.values()) / min(parse_cpu):.2f}x pandas' CPU")
    print(f"server peak memory    : {growth / 1e6:.0f} MB above rest in its largest process = {mem_ratio:.2f}x the file (goal < 4)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
