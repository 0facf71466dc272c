"""Real server and worker processes for the job tests, on loopback only."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[2]
STARTUP_TIMEOUT_S = 120.0  # two HTTP processes import the app at once, on 2 loaded cores


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ddfs_env(database_url: str, data_dir: Path, **extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        DDFS_DATABASE_URL=database_url, DDFS_DATA_DIR=str(data_dir), DDFS_JOB_PLUGINS="tests.jobs.slow_kind",
        DDFS_HEARTBEAT_S="0.5", DDFS_LOG_LEVEL="warning", DDFS_SERVE_WORKERS="2", PYTHONPATH=str(REPO) + os.pathsep + env.get("PYTHONPATH", ""),
    )
    env.update(extra)
    return env


PASSWORD = "a long enough password"


def admin_token(database_url: str, data_dir: Path, name: str = "ada") -> str:
    """Migrate, add admin ``name`` (password :data:`PASSWORD`) and return a write token of
    theirs, through the real CLI (for servers run with ``DDFS_AUTH=on``)."""
    env = ddfs_env(database_url, data_dir, DDFS_PASSWORD=PASSWORD)

    def cli(*args: str) -> str:
        return subprocess.run([sys.executable, "-m", "ddfs.cli", *args], env=env, cwd=REPO, check=True, capture_output=True,
                              text=True).stdout

    cli("migrate")
    cli("user", "add", name, "--role", "admin")
    return cli("token", "create", name, "--scope", "write").strip().splitlines()[-1]


def wait_healthy(base: str, timeout: float = STARTUP_TIMEOUT_S) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if httpx.get(base + "/api/v1/health", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    raise TimeoutError(f"{base} did not become healthy in {timeout} s")


class Server:
    """``ddfs serve`` with two HTTP processes (DDFS_SERVE_WORKERS, whatever the machine's cores)."""

    def __init__(self, database_url: str, data_dir: Path, *, port: int | None = None, log_path: Path | None = None, **extra: str):
        self.port = port or free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self._log = log_path.open("w") if log_path is not None else None
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "ddfs.cli", "serve", "--port", str(self.port)], env=ddfs_env(database_url, data_dir, **extra), cwd=REPO,
            start_new_session=True, stderr=self._log,
        )
        wait_healthy(self.base)

    def stop(self, sig: int = signal.SIGTERM) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, sig)  # the server and its pool's children
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


class Worker:
    def __init__(self, database_url: str, data_dir: Path, *, log_path: Path | None = None, **extra: str):
        self._log = log_path.open("w") if log_path is not None else None
        self.proc = subprocess.Popen([sys.executable, "-m", "ddfs.cli", "worker"], env=ddfs_env(database_url, data_dir, **extra), cwd=REPO,
                                     stderr=self._log)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.kill()


@contextmanager
def running(*procs):
    try:
        yield procs
    finally:
        for p in procs:
            p.stop()


def cmdline(pid: int) -> str:
    """The command line of process ``pid``; "" once it has exited (a child listed from /proc a moment
    ago may be gone, or reaped, by the time it is read)."""
    try:
        return Path(f"/proc/{pid}/cmdline").read_text()
    except OSError:
        return ""


def wait_for(predicate, *, timeout: float, interval: float = 0.2, what: str = "condition"):
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        last = predicate()
        if last:
            return last
        time.sleep(interval)
    raise TimeoutError(f"{what} not reached in {timeout} s (last: {last!r})")
