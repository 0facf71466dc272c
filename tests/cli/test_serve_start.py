"""``ddfs serve`` as a user starts it: a busy port is said first, the start is quiet."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

SERVE_TIMEOUT_S = 120  # two HTTP processes import the app at once, on 2 loaded cores


def _serve(port: int, data_dir, **env) -> subprocess.Popen:
    env = dict(os.environ, DDFS_DATABASE_URL=f"sqlite:///{data_dir / 'ddfs.db'}", DDFS_DATA_DIR=str(data_dir),
               DDFS_JOB_WORKERS="0", DDFS_SERVE_WORKERS="2", **env)
    return subprocess.Popen([sys.executable, "-m", "ddfs.cli", "serve", "--port", str(port)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_busy_port_is_said_before_the_banner_with_what_to_do(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = _serve(port, tmp_path)
        out, err = proc.communicate(timeout=SERVE_TIMEOUT_S)
    assert proc.returncode != 0
    assert f"port {port} on 127.0.0.1 is already in use" in err and f"--port {port + 1}" in err, err
    assert "DDFS Lab on http://" not in out  # no URL promised that does not answer
    assert "Traceback" not in err and "Errno 98" not in err
    assert not (tmp_path / "ddfs.db").exists()  # nothing migrated for a server that cannot start


def test_a_start_has_no_alembic_plugin_lines_and_answers(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = _serve(port, tmp_path, DDFS_LOG_LEVEL="info")
    try:
        deadline = time.monotonic() + SERVE_TIMEOUT_S
        while True:
            assert proc.poll() is None, proc.communicate()
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/v1/health", timeout=2) as r:
                    assert r.status == 200
                    break
            except OSError:
                assert time.monotonic() < deadline, "ddfs serve did not answer"
                time.sleep(0.2)
    finally:
        proc.terminate()
        out, err = proc.communicate(timeout=SERVE_TIMEOUT_S)
    log = out + err
    assert "alembic.runtime.plugins" not in log, log
    # The migrations themselves are still reported, each once, before the two HTTP processes start.
    migrations = list((Path(__file__).resolve().parents[2] / "migrations" / "versions").glob("0*.py"))
    assert log.count("Running upgrade") == len(migrations), log
    assert f"DDFS Lab on http://127.0.0.1:{port}" in out
