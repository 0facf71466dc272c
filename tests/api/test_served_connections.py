"""The connection bounds of a real ``ddfs serve`` (auth on, two HTTP processes, SQLite, no job
workers so that a job stays queued and its event stream open): slow headers, a stalled body,
idle keep-alive connections, and event streams per principal."""

from __future__ import annotations

import socket
import time

import httpx
import numpy as np
import pytest

from tests.api.test_served_limits import _signed_in, start_served
from tests.jobs.procs import Server, wait_for

pytestmark = pytest.mark.slow
HEADER_TIMEOUT_S, BODY_IDLE_S, KEEP_ALIVE_S, STREAMS = 2, 2, 2, 3
#: How long a test waits for the server to close a connection it should close (far above the timeouts).
CLOSE_WAIT_S = 60


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    served = start_served(tmp_path_factory.mktemp("served-connections"), DDFS_JOB_WORKERS="0",
                          DDFS_HEADER_TIMEOUT_S=str(HEADER_TIMEOUT_S), DDFS_BODY_IDLE_TIMEOUT_S=str(BODY_IDLE_S),
                          DDFS_KEEP_ALIVE_S=str(KEEP_ALIVE_S), DDFS_MAX_STREAMS_PER_PRINCIPAL=str(STREAMS))
    try:
        yield served
    finally:
        served.stop()


def _closed_by_server(sock: socket.socket) -> bool:
    """True once the server closes ``sock`` (reading what it sent before, if anything)."""
    sock.settimeout(CLOSE_WAIT_S)
    try:
        while sock.recv(65536):
            pass
        return True
    except ConnectionResetError:
        return True
    except socket.timeout:
        return False


def test_connections_that_never_finish_their_headers_are_closed(server):
    silent = [socket.create_connection(("127.0.0.1", server.port)) for _ in range(20)]
    partial = [socket.create_connection(("127.0.0.1", server.port)) for _ in range(20)]
    for sock in partial:
        sock.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
    started = time.monotonic()
    try:
        assert all(_closed_by_server(s) for s in silent + partial)
        print(f"40 connections without complete headers closed by the server after {time.monotonic() - started:.1f} s "
              f"(DDFS_HEADER_TIMEOUT_S={HEADER_TIMEOUT_S})")
    finally:
        for sock in silent + partial:
            sock.close()
    assert httpx.get(f"{server.base}/api/v1/health", timeout=30).status_code == 200


def test_an_idle_keep_alive_connection_is_closed(server):
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        sock.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        assert sock.recv(65536).startswith(b"HTTP/1.1 200")
        assert _closed_by_server(sock)


def test_a_body_that_stalls_is_a_408(server):
    with socket.create_connection(("127.0.0.1", server.port)) as sock:
        sock.sendall(b"POST /api/v1/auth/login HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                     b"Content-Length: 200\r\n\r\n" + b'{"name": "erin", ')
        sock.settimeout(CLOSE_WAIT_S)
        # The headers and the body of the answer may come in separate segments: read to the close.
        answer = b""
        try:
            while chunk := sock.recv(65536):
                answer += chunk
        except ConnectionResetError:
            pass
        assert answer.startswith(b"HTTP/1.1 408") and b"DDFS_BODY_IDLE_TIMEOUT_S" in answer, answer[:600]


def _open_stream(server: Server, client: httpx.Client, job_id: int) -> tuple[socket.socket, bytes]:
    cookies = "; ".join(f"{k}={v}" for k, v in client.cookies.items())
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=CLOSE_WAIT_S)
    sock.sendall(f"GET /api/v1/jobs/{job_id}/events HTTP/1.1\r\nHost: 127.0.0.1\r\nCookie: {cookies}\r\n\r\n".encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = sock.recv(65536)
        if not chunk:
            break
        head += chunk
    return sock, head


def test_event_streams_are_capped_per_principal_and_others_read_on(server):
    engineer, viewer = _signed_in(server.base, "erin"), _signed_in(server.base, "vic")
    try:
        rig = engineer.post("/api/v1/rigs/presets/paper")
        assert rig.status_code == 201, rig.text
        job = engineer.post("/api/v1/jobs", json={"kind": "simulate", "rig_id": rig.json()["id"], "params": {"duration_s": 0.2}})
        assert job.status_code == 202, job.text
        job_id = job.json()["id"]  # stays queued: the server runs no jobs
        # Two HTTP processes, each with its own count: the viewer's first 2 x STREAMS streams
        # may all be taken, then every further one is refused, whichever process it reaches.
        opened, refused = [], []
        for _ in range(2 * STREAMS + 4):
            sock, head = _open_stream(server, viewer, job_id)
            (opened if head.startswith(b"HTTP/1.1 200") else refused).append((sock, head))
        assert STREAMS <= len(opened) <= 2 * STREAMS and len(refused) >= 4
        assert all(h.startswith(b"HTTP/1.1 429") and b"retry-after" in h.lower() for _, h in refused), refused[0][1]
        # Another principal streams and reads meanwhile.
        sock, head = _open_stream(server, engineer, job_id)
        assert head.startswith(b"HTTP/1.1 200"), head
        sock.close()
        reads = []
        for _ in range(20):
            started = time.monotonic()
            assert engineer.get(f"/api/v1/jobs/{job_id}").status_code == 200
            reads.append(time.monotonic() - started)
        print(f"{len(opened)} streams of the viewer open, {len(refused)} refused; the engineer's reads meanwhile "
              f"p50 {1e3 * np.median(reads):.0f} ms, worst {1e3 * max(reads):.0f} ms")
        # A closed stream gives its slot back.
        for sock, _ in opened + refused:
            sock.close()

        def reopened() -> bool:
            s, h = _open_stream(server, viewer, job_id)
            s.close()
            return h.startswith(b"HTTP/1.1 200")

        wait_for(reopened, timeout=CLOSE_WAIT_S, what="a stream slot given back")
    finally:
        engineer.close()
        viewer.close()
