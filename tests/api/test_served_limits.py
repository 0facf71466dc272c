"""The limits of a real ``ddfs serve`` (auth on, two HTTP processes, SQLite; loopback only),
probed the way a hostile or clumsy client would: each case bounded in count and time."""

from __future__ import annotations

import csv
import io
import json
import os
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

import h5py
import httpx
import numpy as np
import pytest

from tests.ingest.writers import write_mat73
from tests.tolerances import SIGN_IN_BODY_MEMORY_MB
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


def start_served(data_dir, **settings: str) -> Server:
    """``ddfs serve`` with auth on, on its own SQLite file, with an engineer (erin) and a viewer (vic)."""
    url = f"sqlite:///{data_dir / 'ddfs.db'}"
    env = ddfs_env(url, data_dir, DDFS_PASSWORD=PASSWORD)
    for name, role in (("erin", "engineer"), ("vic", "viewer")):
        subprocess.run([sys.executable, "-m", "ddfs.cli", "user", "add", name, "--role", role], env=env, cwd=REPO,
                       check=True, capture_output=True, timeout=120)
    return Server(url, data_dir, log_path=data_dir / "server.log", DDFS_AUTH="on", **settings)


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    server = start_served(tmp_path_factory.mktemp("served-limits"), DDFS_JOB_WORKERS="1")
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


def _tree_rss_mb(pid: int) -> float:
    """Resident memory of a process and all its descendants, MB."""
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        try:
            for task in os.listdir(f"/proc/{p}/task"):
                todo += [int(c) for c in open(f"/proc/{p}/task/{task}/children").read().split()]
            total += next(int(line.split()[1]) for line in open(f"/proc/{p}/status") if line.startswith("VmRSS"))
        except (FileNotFoundError, ProcessLookupError, StopIteration):
            pass
    return total / 1024


def _send_body(port: int, head: bytes, body_bytes: int, *, chunked: bool, deadline_s: float = 30.0) -> tuple[bytes, float, int]:
    """Send ``head`` then up to ``body_bytes`` of body, 1 MiB at a time, until the server
    answers; return (its first bytes, seconds to them, bytes of body sent)."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=deadline_s)
    sent, answer, state = [0], [b""], {}
    started = time.monotonic()

    def send() -> None:
        block = b"x" * (1 << 20)
        try:
            sock.sendall(head)
            while sent[0] < body_bytes and not answer[0]:
                sock.sendall(b"100000\r\n" + block + b"\r\n" if chunked else block)
                sent[0] += len(block)
        except OSError as exc:  # the server closed the connection after answering: expected
            state["error"] = exc

    sender = threading.Thread(target=send, daemon=True)
    sender.start()
    try:
        answer[0] = sock.recv(4096)
        took = time.monotonic() - started
    finally:
        sender.join(timeout=deadline_s)
        sock.close()
    return answer[0], took, sent[0]


@pytest.mark.parametrize("chunked", [False, True], ids=["declared", "chunked"])
def test_a_250_mib_sign_in_body_is_refused_at_once_and_costs_no_memory(served, chunked):
    port = served.server.port
    rss_before = _tree_rss_mb(served.server.proc.pid)
    framing = b"Transfer-Encoding: chunked\r\n" if chunked else f"Content-Length: {250 << 20}\r\n".encode()
    head = b"POST /api/v1/auth/login HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n" + framing + b"\r\n"
    answer, took, sent = _send_body(port, head, 250 << 20, chunked=chunked)
    rss_after = _tree_rss_mb(served.server.proc.pid)
    print(f"sign-in body ({'chunked' if chunked else 'declared 250 MiB'}): {answer.split(b' ', 2)[1].decode()} after {took:.3f} s, "
          f"{sent >> 20} MiB sent, server memory {rss_before:.0f} -> {rss_after:.0f} MB")
    assert answer.startswith(b"HTTP/1.1 413") and b"connection: close" in answer.lower()
    assert sent < 250 << 20  # answered while the body was still being sent: it was never read whole
    assert rss_after - rss_before < SIGN_IN_BODY_MEMORY_MB
    assert served.engineer.get("/api/v1/auth/me").status_code == 200  # the server serves on


def test_a_body_is_not_read_before_its_sender_is_authenticated(served):
    # Headers of a 60 KiB job submission (within the JSON limit) and 100 bytes of it, no credentials:
    # the 401 comes while the body is still unsent (FastAPI used to wait for the whole body first).
    head = (b"POST /api/v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            b"Content-Length: 61440\r\n\r\n" + b'{"kind": "' + b"x" * 90)
    sock = socket.create_connection(("127.0.0.1", served.server.port), timeout=30)
    try:
        sock.sendall(head)
        answer = sock.recv(4096)
    finally:
        sock.close()
    assert answer.startswith(b"HTTP/1.1 401"), answer[:200]


def test_a_multipart_without_its_file_and_a_json_body_with_two_content_types_are_422(served):
    r = served.engineer.post("/api/v1/datasets", data={"kind": "friction"}, files={"other": ("x.csv", b"a,b\n1,2\n")})
    assert r.status_code == 422 and "file" in r.json()["detail"], r.text
    body = '{"meta": ' + '{"a": ' * 300 + "1" + "}" * 301
    cookies = "; ".join(f"{k}={v}" for k, v in served.engineer.cookies.items())
    raw = (f"PATCH /api/v1/datasets/1 HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Type: text/plain\r\n"
           f"Cookie: {cookies}\r\nX-CSRF-Token: {served.engineer.cookies['ddfs_csrf']}\r\nContent-Length: {len(body)}\r\n"
           f"Connection: close\r\n\r\n{body}").encode()
    sock = socket.create_connection(("127.0.0.1", served.server.port), timeout=30)
    try:
        sock.sendall(raw)
        answer = b""
        while chunk := sock.recv(65536):
            answer += chunk
    finally:
        sock.close()
    assert answer.startswith(b"HTTP/1.1 422") and b"nested 301 levels deep" in answer, answer[:300]


def test_120_concurrent_sign_ins_give_no_500_and_reads_go_on(served):
    """100 right and 20 wrong passwords at once from one address, while a reader lists datasets."""
    results: list[tuple[str, int, str | None]] = []
    reads: list[float] = []
    read_statuses: set[int] = set()
    stop = threading.Event()

    def sign_in(name: str, password: str) -> None:
        with httpx.Client(base_url=served.base, timeout=120) as c:
            r = c.post("/api/v1/auth/login", json={"name": name, "password": password})
            results.append((name, r.status_code, r.headers.get("retry-after")))

    def read() -> None:
        while not stop.is_set():
            started = time.monotonic()
            read_statuses.add(served.engineer.get("/api/v1/datasets").status_code)
            reads.append(time.monotonic() - started)
            time.sleep(0.05)

    reader = threading.Thread(target=read)
    reader.start()
    workers = [threading.Thread(target=sign_in, args=("erin", PASSWORD)) for _ in range(100)]
    workers += [threading.Thread(target=sign_in, args=("nobody", "wrong password")) for _ in range(20)]
    started = time.monotonic()
    for w in workers:
        w.start()
    for w in workers:
        w.join(timeout=300)
    took = time.monotonic() - started
    stop.set()
    reader.join(timeout=60)
    statuses = sorted({s for _, s, _ in results})
    p99 = float(np.percentile(reads, 99)) if reads else float("nan")
    print(f"120 concurrent sign-ins in {took:.1f} s: " + ", ".join(f"{s} x {sum(1 for _, t, _ in results if t == s)}" for s in statuses)
          + f"; {len(reads)} reads meanwhile, p50 {1e3 * np.median(reads):.0f} ms, p99 {1e3 * p99:.0f} ms, worst {1e3 * max(reads):.0f} ms")
    assert len(results) == 120 and 500 not in statuses and read_statuses == {200}
    assert {s for n, s, _ in results if n == "erin"} <= {200, 503}
    assert {s for n, s, _ in results if n == "nobody"} <= {401, 429, 503}
    assert all(retry for _, s, retry in results if s in (429, 503))
    assert sum(1 for n, s, _ in results if n == "erin" and s == 200) > 0
