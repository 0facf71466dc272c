"""An upload of many blocks through a real ``ddfs serve``: the event loop frames the body while
a worker thread hashes and writes the blocks it handed over (``ddfs.api.streamed_upload``).
A client that goes away in the middle leaves no spool or arrays file and nothing stored; the
same bytes sent whole are stored with their own sha256, values intact."""

from __future__ import annotations

import hashlib
import json
import socket

import httpx
import numpy as np
import pytest

from ddfs.api.streamed_upload import BLOCK_BYTES, BLOCKS_AHEAD
from tests.api.helpers import sweep_csv
from tests.jobs.procs import Server, running, wait_for

pytestmark = pytest.mark.slow
META = json.dumps({"inputs": ["u1"], "outputs": ["y1", "y2"]})
BOUNDARY = "streamb0undary"


def _body(csv: bytes) -> tuple[bytes, bytes]:
    """The multipart body up to the file's bytes, and its end."""
    fields = b"".join(f'--{BOUNDARY}\r\nContent-Disposition: form-data; name="{k}"\r\n\r\n{v}\r\n'.encode()
                      for k, v in {"kind": "sweep_sine", "meta": META}.items())
    head = fields + (f'--{BOUNDARY}\r\nContent-Disposition: form-data; name="file"; filename="run.csv"\r\n'
                     "Content-Type: text/csv\r\n\r\n").encode()
    return head, f"\r\n--{BOUNDARY}--\r\n".encode()


def test_a_client_gone_mid_body_leaves_nothing_and_a_whole_body_is_stored_intact(tmp_path):
    log = tmp_path / "serve.log"
    csv, columns = sweep_csv(n=250_000)
    # More blocks than the loop may frame ahead of the writing thread: several hand-overs.
    assert len(csv) > 2 * BLOCKS_AHEAD * BLOCK_BYTES
    head, tail = _body(csv)
    server = Server(f"sqlite:///{tmp_path / 'ddfs.db'}", tmp_path, log_path=log, DDFS_LOG_LEVEL="info")
    spool = tmp_path / "tmp"
    with running(server):
        sock = socket.create_connection(("127.0.0.1", server.port))
        sock.sendall(f"POST /api/v1/datasets HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: multipart/form-data; boundary={BOUNDARY}\r\n"
                     f"Content-Length: {len(head) + len(csv) + len(tail)}\r\n\r\n".encode() + head)
        half = len(csv) // 2
        for at in range(0, half, 1 << 16):  # as a client on a network sends it
            sock.sendall(csv[at:min(at + (1 << 16), half)])
        wait_for(lambda: any(spool.glob("upload-*")), timeout=60, what="the upload's spool file")
        sock.close()
        wait_for(lambda: not any(spool.glob("upload-*")), timeout=60, what="the spool and arrays files to be removed")
        assert httpx.get(server.base + "/api/v1/datasets", timeout=10).json()["total"] == 0
        wait_for(lambda: "client went away during POST /api/v1/datasets" in log.read_text(), timeout=30, what="the server's note")
        assert "unhandled error" not in log.read_text()  # a client gone is not a server error

        def chunks():
            yield head
            for at in range(0, len(csv), 1 << 16):
                yield csv[at:at + (1 << 16)]
            yield tail

        r = httpx.post(server.base + "/api/v1/datasets", content=chunks(), timeout=120,
                       headers={"Content-Type": f"multipart/form-data; boundary={BOUNDARY}"})
        assert r.status_code == 201, r.text
        stored = r.json()
        assert stored["sha256"] == hashlib.sha256(csv).hexdigest() and stored["size"] == len(csv)
        original = httpx.get(f"{server.base}/api/v1/datasets/{stored['id']}/file", timeout=60).content
        assert original == csv
        data = httpx.get(f"{server.base}/api/v1/datasets/{stored['id']}/data", params={"channels": "y2", "max_points": 10**6},
                         timeout=60).json()
        assert not data["decimated"]
        np.testing.assert_array_equal(np.asarray(data["channels"]["y2"]), columns["y2"])
        assert not list(spool.glob("upload-*"))
