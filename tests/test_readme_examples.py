"""The README's API examples, run as written (shell and Python) against a real ``ddfs serve`` on
the database ``ddfs demo`` leaves (a short campaign, the same code), from the folder it ran in."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ddfs.science.virtual_bench import CampaignPlan
from ddfs.services.demo import run_demo
from ddfs.settings import Settings
from ddfs.storage.database import make_engine, make_session_factory
from ddfs.storage.migrate import upgrade
from tests.browser.conftest import start_server, stop_server
from tests.tolerances import ROUND_OFF_RTOL

README = Path(__file__).resolve().parents[1] / "README.md"
README_URL = "http://127.0.0.1:8000/api/v1"
README_SERVER = "http://127.0.0.1:8000"  # the Python example's client takes the server, not the API's prefix
# The demo at one centre-of-gravity height with short records: the README's files are among them.
SHORT_DEMO = CampaignPlan(sweep_duration_s=4.0, sync_duration_s=0.5)
EXAMPLE_TIMEOUT_S = 240


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README.read_text(), flags=re.S)


def _api_example(language: str, url: str = README_URL) -> str:
    found = [b for b in _blocks(language) if url in b]
    assert len(found) == 1, f"one {language} block of the README calls {url}"
    return found[0]


@pytest.fixture(scope="module")
def demo_server(tmp_path_factory):
    """``ddfs demo`` then ``ddfs serve`` in one folder, as the README's first command does."""
    folder = tmp_path_factory.mktemp("readme")
    data = folder / "data"
    settings = Settings(database_url=f"sqlite:///{data / 'ddfs.db'}", data_dir=data, job_workers=0)
    data.mkdir()
    engine = make_engine(settings.database_url)
    upgrade(engine)
    run_demo(settings=settings, factory=make_session_factory(engine), plan=SHORT_DEMO, z_values=(0.15,), say=lambda _: None)
    engine.dispose()
    url, proc = start_server(data)
    try:
        yield folder, f"{url}/api/v1"
    finally:
        stop_server(proc)


def _run(cmd: list[str], folder: Path) -> str:
    r = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=EXAMPLE_TIMEOUT_S, env=dict(os.environ))
    assert r.returncode == 0 and not r.stderr.strip(), f"{r.stdout}\n{r.stderr}"
    return r.stdout


def test_the_shell_example_runs_on_the_demo_database(demo_server):
    if shutil.which("curl") is None:
        pytest.fail("curl is not installed: the README's shell example uses it")
    folder, api = demo_server
    script = "set -euo pipefail\n" + _api_example("sh").replace(README_URL, api)
    out = _run(["bash", "-c", script], folder)
    modes, end = json.JSONDecoder().raw_decode(out)  # curl prints the two answers back to back
    job = json.loads(out[end:])
    assert modes["configuration"]["Z_g"] == pytest.approx(0.15, rel=ROUND_OFF_RTOL) and len(modes["modes"]) == 5
    assert job["kind"] == "frf_estimate" and job["params"]["segment_s"] == 1.0
    assert job["rig_id"] == 1 and len(job["dataset_ids"]) == 1 and job["dataset_ids"][0] > 1  # a new dataset, not the demo's 1


def test_the_python_example_runs_on_the_demo_database(demo_server):
    folder, api = demo_server
    out = _run([sys.executable, "-c", _api_example("python", README_SERVER).replace(README_SERVER, api.removesuffix("/api/v1"))], folder)
    status, force, unit = out.split()
    assert status == "succeeded" and float(force) > 0 and unit == "N"
