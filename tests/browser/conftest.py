"""A real ``ddfs serve`` on a temporary SQLite database, and Debian's Chromium driven by Playwright.

The server is started once per session as a subprocess (exactly as an engineer starts it) and
stopped afterwards. Chromium is the system package (``/usr/bin/chromium``): a browser is never
downloaded at test time. Every page a test opens records console errors and failed requests;
the ``page`` fixture fails the test when any occurred.
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Iterator

import pytest

REPO = Path(__file__).resolve().parents[2]
SCREENSHOTS = REPO / "test-output" / "screenshots"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
# generous: a server starting beside other test runs on two shared cores took over 60 s
SERVER_START_TIMEOUT_S = 180.0
VIEWPORT = {"width": 1440, "height": 900}
#: How long a page may take to show what its scripts fetch, ms: a busy host costs time, not a
#: failure (a wait for the network to fall quiet, 30 s, failed once under a load of 4).
PAGE_SHOWN_TIMEOUT_MS = 120_000


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until_healthy(url: str, proc: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"ddfs serve exited with {proc.returncode}:\n{proc.stdout.read() if proc.stdout else ''}")
        try:
            with urllib.request.urlopen(f"{url}/api/v1/health", timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.2)
    raise RuntimeError(f"ddfs serve did not answer {url}/api/v1/health within {timeout_s} s")


def start_server(data_dir: Path, env: dict[str, str] | None = None) -> tuple[str, subprocess.Popen]:
    """``python -m ddfs.cli serve`` on a free port with its own SQLite file under ``data_dir``
    (``env``: more settings, e.g. ``DDFS_AUTH``)."""
    port = free_port()
    env = {**os.environ, "DDFS_DATABASE_URL": f"sqlite:///{data_dir / 'ddfs.db'}", "DDFS_DATA_DIR": str(data_dir),
           "DDFS_LOG_LEVEL": "warning", **(env or {})}
    log = open(data_dir / "serve.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "ddfs.cli", "serve", "--port", str(port)], env=env,
                            stdout=log, stderr=subprocess.STDOUT, cwd=str(REPO))
    url = f"http://127.0.0.1:{port}"
    try:
        wait_until_healthy(url, proc, SERVER_START_TIMEOUT_S)
    except BaseException:
        stop_server(proc)
        raise RuntimeError(f"{(data_dir / 'serve.log').read_text()}")
    return url, proc


def start_auth_server(data_dir: Path, users: dict[str, str], password: str) -> tuple[str, subprocess.Popen]:
    """:func:`start_server` with ``DDFS_AUTH=on`` and ``users`` ({name: role}) added first by
    ``ddfs user add``, each with ``password``."""
    env = {**os.environ, "DDFS_DATABASE_URL": f"sqlite:///{data_dir / 'ddfs.db'}", "DDFS_DATA_DIR": str(data_dir),
           "DDFS_PASSWORD": password}
    for name, role in users.items():
        subprocess.run([sys.executable, "-m", "ddfs.cli", "user", "add", name, "--role", role], env=env, cwd=REPO,
                       check=True, capture_output=True, timeout=120)
    return start_server(data_dir, env={"DDFS_AUTH": "on"})


def shown(page, timeout_ms: float = PAGE_SHOWN_TIMEOUT_MS) -> None:
    """Until no placeholder of the page's main shows (``.loading``: "Loading jobs…", "Computing
    the sweeps…"): its scripts have fetched and drawn what they put there (or said why not)."""
    from playwright.sync_api import expect

    expect(page.locator("main .loading:visible")).to_have_count(0, timeout=timeout_ms)


def unfold(page, scope: str = "body", timeout_ms: float = 60_000) -> None:
    """Open every folded part under ``scope`` (tables, table groups, folded figures) and wait
    until the folded figures are drawn (they are drawn when first opened)."""
    page.evaluate("(s) => document.querySelectorAll(s + ' details:not([open])').forEach((d) => { d.open = true; })", scope)
    page.wait_for_function("(s) => [...document.querySelectorAll(s + ' details.figure-fold')].every((d) => d.dataset.state === 'drawn')",
                           arg=scope, timeout=timeout_ms)


def stop_server(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def launch_chromium(playwright):
    exe = shutil.which("chromium") or "/usr/bin/chromium"
    if not Path(exe).exists():
        pytest.fail("Debian's chromium is not installed (apt-get install chromium); browser tests never download one")
    return playwright.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS, headless=True)


@pytest.fixture(scope="session")
def server(tmp_path_factory) -> Iterator[str]:
    url, proc = start_server(tmp_path_factory.mktemp("ddfs-browser"))
    try:
        yield url
    finally:
        stop_server(proc)


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = launch_chromium(p)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="session")
def screenshots() -> Path:
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    return SCREENSHOTS


class PageProblems(list):
    """Console errors, uncaught exceptions and failed requests seen by one page.

    Chromium logs every 4xx response as a console error ("Failed to load resource"). A test
    that provokes one on purpose (a rejected upload) lists the status in ``page.expected_statuses``.
    """


_LOAD_FAILED = re.compile(r"Failed to load resource: the server responded with a status of (\d+)")


class _WatchedPage:
    """A page of a new browser context whose console errors, uncaught exceptions and failed
    requests are collected in ``page.problems`` (the statuses in ``page.expected_statuses``
    excepted)."""

    def __init__(self, browser, base_url: str):
        self.context = browser.new_context(viewport=VIEWPORT, base_url=base_url, accept_downloads=True)
        pg = self.context.new_page()
        problems = PageProblems()
        pg.expected_statuses = set()

        def on_console(msg) -> None:
            if msg.type != "error":
                return
            failed = _LOAD_FAILED.search(msg.text)
            if failed and int(failed.group(1)) in pg.expected_statuses:
                return
            problems.append(f"console.error: {msg.text} ({msg.location.get('url', '')})")

        pg.on("console", on_console)
        pg.on("pageerror", lambda e: problems.append(f"uncaught: {e}"))
        pg.on("requestfailed", lambda r: problems.append(f"request failed: {r.url} ({r.failure})")
              if r.failure and "ERR_ABORTED" not in r.failure else None)
        pg.problems = problems
        self.page = pg


def watched_page(browser, base_url: str) -> Iterator:
    """Yield a watched page on ``base_url``; fail when it reported any problem (for a ``page``-like
    fixture on a server of a test module's own)."""
    w = _WatchedPage(browser, base_url)
    try:
        yield w.page
    finally:
        w.context.close()
    assert not w.page.problems, "the page reported errors:\n" + "\n".join(w.page.problems)


@pytest.fixture
def page(browser, server):
    yield from watched_page(browser, server)
