"""An upload of many blocks through a real ``ddfs serve``: the event loop frames the body while
a worker thread hashes and writes the blocks it handed over (``ddfs.api.streamed_upload``).
A client that goes away in the middle leaves no spool or arrays file and nothing stored; the
same bytes sent whole are stored with their own sha256, values intact."""

from __future__ import annotations

import asyncio
import hashlib
import json
import socket
import time

import httpx
import numpy as np
import pytest

from ddfs.api.streamed_upload import BLOCK_BYTES, BLOCKS_AHEAD
from tests.api.helpers import multipart_around, sweep_csv
from tests.jobs.procs import Server, running, wait_for

pytestmark = pytest.mark.slow
META = json.dumps({"inputs": ["u1"], "outputs": ["y1", "y2"]})
BOUNDARY = "streamb0undary"


def test_a_client_gone_mid_body_leaves_nothing_and_a_whole_body_is_stored_intact(tmp_path):
    log = tmp_path / "serve.log"
    csv, columns = sweep_csv(n=250_000)
    # More blocks than the loop may frame ahead of the writing thread: several hand-overs.
    assert len(csv) > 2 * BLOCKS_AHEAD * BLOCK_BYTES
    head, tail = multipart_around(BOUNDARY, {"kind": "sweep_sine", "meta": META})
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


def test_a_cancelled_request_waits_for_the_write_it_handed_over(tmp_path):
    """asyncio cancels the task that a cancelled task awaits: unshielded, the write task was
    cancelled with the request while its thread went on, and the spool file was closed and
    removed under it (then ``on_file`` started a parse child for a file gone). The request is
    cancelled while the loop waits for a slow write; the file must outlive the thread's work,
    and be gone once the request has ended."""
    from starlette.requests import Request

    from ddfs.api.streamed_upload import receive_upload

    head, tail = multipart_around(BOUNDARY, {}, filename="a.csv")
    body = head + b"x" * (3 * BLOCKS_AHEAD * BLOCK_BYTES) + tail
    seen: list[bool] = []

    def on_file(path, filename, fields):  # the route starts its parse child here
        time.sleep(0.5)  # a slow child start, or a slow disk
        seen.append(path.exists())

    async def main():
        chunks = [body[i:i + (1 << 16)] for i in range(0, len(body), 1 << 16)]

        async def receive():
            await asyncio.sleep(0)
            return {"type": "http.request", "body": chunks.pop(0), "more_body": bool(chunks)} if chunks else {"type": "http.disconnect"}

        scope = {"type": "http", "method": "POST", "path": "/", "headers": [(b"content-type", f"multipart/form-data; boundary={BOUNDARY}".encode())]}
        task = asyncio.ensure_future(receive_upload(Request(scope, receive), file_field="file", tmp_dir=tmp_path, max_bytes=1 << 30,
                                                    on_file=on_file))
        await asyncio.sleep(0.2)  # the loop has framed BLOCKS_AHEAD blocks and waits for the first write
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task

    asyncio.run(main())
    assert seen == [True]  # the thread's work was done before the upload was aborted
    assert not list(tmp_path.iterdir())
