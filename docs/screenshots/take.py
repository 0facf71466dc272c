"""The screenshots of docs/screenshots/: what a reader sees first (one 1440 x 900 screen) of the
demo's campaign page, its modal_compare job page and the paper page, in headless Chromium.

    .venv/bin/python docs/screenshots/take.py        # builds the demo in a temporary store

The demo is ``ddfs demo``'s campaign (services.demo.run_demo, default records) in a fresh SQLite
store, served by a real ``ddfs serve``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from tests.browser.conftest import VIEWPORT, launch_chromium, start_server, stop_server  # noqa: E402

OUT = Path(__file__).resolve().parent


def build_demo(data_dir: Path) -> int:
    from ddfs.services.demo import run_demo
    from ddfs.settings import Settings
    from ddfs.storage.database import make_engine, make_session_factory
    from ddfs.storage.migrate import upgrade

    settings = Settings(database_url=f"sqlite:///{data_dir / 'ddfs.db'}", data_dir=data_dir, job_workers=0)
    engine = make_engine(settings.database_url)
    upgrade(engine)
    summary = run_demo(settings=settings, factory=make_session_factory(engine), say=lambda line: None)
    engine.dispose()
    return summary.rig_id


def main() -> None:
    import httpx
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="ddfs-shots-") as tmp:
        rig_id = build_demo(Path(tmp))
        url, proc = start_server(Path(tmp))
        try:
            jobs = httpx.get(f"{url}/api/v1/jobs", params={"kind": "modal_compare", "status": "succeeded", "limit": 1}).json()["items"]
            with sync_playwright() as p:
                browser = launch_chromium(p)
                page = browser.new_context(viewport=VIEWPORT, base_url=url).new_page()
                for name, path, ready in (
                        ("campaign", f"/rigs/{rig_id}/campaign", "() => performance.getEntriesByName('ddfs:views-drawn').length > 0"),
                        ("job-modal-compare", f"/jobs/{jobs[0]['id']}", "() => document.querySelector('#job-result').dataset.state === 'drawn'"),
                        ("paper", "/paper", "() => document.querySelector('#paper-status').dataset.state === 'ready'")):
                    page.goto(path)
                    page.wait_for_function(ready, timeout=180_000)
                    page.wait_for_timeout(300)
                    page.screenshot(path=str(OUT / f"{name}.png"))
                    print(OUT / f"{name}.png")
                browser.close()
        finally:
            stop_server(proc)


if __name__ == "__main__":
    main()
