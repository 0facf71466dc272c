"""``ddfs serve`` SIGKILLed in the middle of an upload, while its parse child is reading the
file as it arrives: the child and the fork server end with it, the next start sweeps the spool
and arrays files, no partial dataset exists, and uploads work again."""

from __future__ import annotations

import json
import signal
import socket
from pathlib import Path

import httpx
import pytest

from tests.api.helpers import multipart_around, sweep_csv
from tests.jobs.procs import Server, cmdline, running, wait_for

pytestmark = pytest.mark.slow
META = json.dumps({"inputs": ["u1"], "outputs": ["y1", "y2"]})


def _descendants(pid: int) -> set[int]:
    parents = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            parents[int(stat.parent.name)] = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError):
            continue
    out, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, parent in parents.items() if parent in frontier} - out
        out |= frontier
    return out


def _parse_children(server_pid: int) -> set[int]:
    """The fork server's children: the parse children."""
    family = _descendants(server_pid)
    forkservers = {p for p in family if "forkserver" in cmdline(p)}
    return {p for p in family if _parent(p) in forkservers}


def _parent(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except OSError:
        return None


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_serve_killed_mid_upload_leaves_nothing(tmp_path):
    url = f"sqlite:///{tmp_path / 'ddfs.db'}"
    csv = sweep_csv(n=60_000)[0]
    boundary = "killb0undary"
    head, tail = multipart_around(boundary, {"kind": "sweep_sine", "meta": META})
    length = len(head) + len(csv) + len(tail)
    server = Server(url, tmp_path)
    try:
        sock = socket.create_connection(("127.0.0.1", server.port))
        sock.sendall(f"POST /api/v1/datasets HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: multipart/form-data; boundary={boundary}\r\n"
                     f"Content-Length: {length}\r\n\r\n".encode() + head + csv[: len(csv) // 2])
        spool = tmp_path / "tmp"
        # The parse child runs (a grandchild: the fork server's child) and the spool file exists.
        wait_for(lambda: any(spool.glob("upload-*")) and _parse_children(server.proc.pid), timeout=60,
                 what="the upload's spool file and parse child")
        family = _descendants(server.proc.pid)
        server.proc.send_signal(signal.SIGKILL)  # the server alone, as an OOM killer would
        server.proc.wait(timeout=30)
        sock.close()
        wait_for(lambda: not any(_alive(p) for p in family), timeout=30, what="the fork server and parse child to exit")
        assert any(spool.glob("upload-*"))  # what the kill left
    finally:
        server.stop(signal.SIGKILL)

    server = Server(url, tmp_path)
    with running(server):
        assert not list((tmp_path / "tmp").glob("upload-*"))
        assert httpx.get(server.base + "/api/v1/datasets", timeout=10).json()["total"] == 0
        r = httpx.post(server.base + "/api/v1/datasets", data={"kind": "sweep_sine", "meta": META},
                       files={"file": ("run.csv", csv, "text/csv")}, timeout=120)
        assert r.status_code == 201, r.text
