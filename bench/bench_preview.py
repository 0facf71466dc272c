"""Import-step preview benchmark (issue 23): the preview of a 100 MB file appears within 300 ms,
because it reads only the file's head.

Two timings on a real ``ddfs serve`` (SQLite, a fresh database), in one run:

- ``api``: ``POST /api/v1/datasets/proposal`` with the file's first MiB and its size, as the
  page sends it (the server detects the settings and parses the first rows), over loopback with
  httpx; beside it, for scale, the time to read the whole file once from the page cache
  (``Path.read_bytes``): what a preview that read the file would cost at the least;
- ``browser``: Debian's Chromium driven by Playwright: from the file's input event on the
  datasets page to the import step shown with its table (the page records it in
  ``data-preview-ms`` of the upload item). The 100 MB file is handed to the browser as a file
  on disk, as a user's drop is.

    python bench/bench_preview.py [--mb 100] [--repeat 5]

Prints the best and median of each, the goal (300 ms) and the margin for a host 1.5x slower.
Take timings under ``flock -x /tmp/bench.lock``, and say the CPU (lscpu) with the figures.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_upload import free_port, write_csv  # noqa: E402

GOAL_S = 0.300
SLOWER_HOST = 1.5
HEAD = 1 << 20


def _serve(tmp: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    env = dict(os.environ, DDFS_DATABASE_URL=f"sqlite:///{tmp / 'bench.db'}", DDFS_DATA_DIR=str(tmp / "data"),
               DDFS_LOG_LEVEL="warning", DDFS_MAX_UPLOAD_MB="1024")
    server = subprocess.Popen([sys.executable, "-m", "ddfs.cli", "serve", "--port", str(port), "--workers", "1"], env=env)
    base = f"http://127.0.0.1:{port}"
    for _ in range(300):
        try:
            if httpx.get(base + "/api/v1/health", timeout=1).status_code == 200:
                return server, base
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    server.terminate()
    raise RuntimeError("ddfs serve did not start")


def _api(base: str, csv: Path, repeat: int) -> list[float]:
    size = csv.stat().st_size
    with csv.open("rb") as fh:
        head = fh.read(HEAD)
    times = []
    with httpx.Client(base_url=base, timeout=60) as client:
        for k in range(repeat + 1):
            t0 = time.perf_counter()
            r = client.post("/api/v1/datasets/proposal", data={"size": str(size)}, files={"file": (csv.name, head)})
            elapsed = time.perf_counter() - t0
            r.raise_for_status()
            if r.json()["problem"] is not None or not r.json()["rows"]:
                raise RuntimeError(f"the proposal found no table: {r.json()['problem']}")
            if k:  # the first warms the server's imports
                times.append(elapsed)
    return times


def _browser(base: str, csv: Path, repeat: int) -> list[float]:
    from playwright.sync_api import sync_playwright

    exe = shutil.which("chromium") or "/usr/bin/chromium"
    times = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=exe, headless=True, args=["--headless", "--no-sandbox", "--disable-gpu"])
        try:
            for k in range(repeat + 1):
                page = browser.new_page(base_url=base)
                page.goto("/datasets")
                page.set_input_files("#upload-input", str(csv))
                selector = f'.upload-item[data-file="{csv.name}"][data-preview-ms]'
                page.wait_for_selector(selector, timeout=60_000)
                ms = float(page.get_attribute(selector, "data-preview-ms"))
                if page.locator(f'.upload-item[data-file="{csv.name}"] .import-stored table').count() != 1:
                    raise RuntimeError("the import step shows no table")
                page.close()
                if k:
                    times.append(ms / 1e3)
        finally:
            browser.close()
    return times


def _line(what: str, times: list[float]) -> str:
    best, median = min(times), statistics.median(times)
    ok = "met" if median * SLOWER_HOST <= GOAL_S else "NOT met"
    return (f"{what:8s} best {best * 1e3:7.1f} ms  median {median * 1e3:7.1f} ms  goal {GOAL_S * 1e3:.0f} ms: "
            f"{median / GOAL_S:.2f} of it; x{SLOWER_HOST} slower host {median * SLOWER_HOST * 1e3:.0f} ms ({ok})")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mb", type=float, default=100.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-browser", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        csv = tmp / "sweep_100MB.csv"
        rows = write_csv(csv, args.mb)
        print(f"file: {csv.stat().st_size / 1e6:.1f} MB, {rows} rows")
        whole = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            csv.read_bytes()
            whole.append(time.perf_counter() - t0)
        server, base = _serve(tmp)
        try:
            api = _api(base, csv, args.repeat)
            print(_line("api", api))
            print(f"{'':8s} reading the whole file once from the page cache: {min(whole) * 1e3:.1f} ms "
                  f"(the proposal is {min(api) / min(whole):.2f} of it)")
            if not args.no_browser:
                print(_line("browser", _browser(base, csv, args.repeat)))
        finally:
            server.terminate()
            server.wait(timeout=30)
    return 0


if __name__ == "__main__":
    sys.exit(main())
