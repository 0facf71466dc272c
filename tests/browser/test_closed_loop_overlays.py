"""End-to-end: the pitch and synchronous-error overlays (Table 5 / Fig. 16, Table 6 / Fig. 18,
Table 7) on a rig's campaign page in headless Chromium against a real ``ddfs serve``: traces
named, units on every axis, links to the jobs and datasets; and the exported campaign report
opened with every network request refused draws them."""

from __future__ import annotations

import json
import time

import httpx
import numpy as np
import pytest

from ddfs.ingest.writers import write_measurement
from ddfs.science.virtual_bench import pitch_error_run, sync_error_run
from ddfs.science.virtual_bench.record import jsonable
from tests.browser.conftest import unfold
from tests.browser.test_dashboard import DRAW_TIMEOUT_MS, PLOT_TRACE, shot
from tests.science.control.rigs import closed_loop_rig

pytestmark = pytest.mark.browser

#: The first closed-loop job of a server compiles (or loads) the loop: minutes on a loaded machine.
JOB_TIMEOUT_S = 600
MODEL = closed_loop_rig()
#: The bench the runs come from: the model's machine as built (stiffer screw 1, softer guides).
TRUTH = MODEL.with_changes(k_e1=MODEL.k_e1 * 1.25, k_bx=MODEL.k_bx * 0.8)
SYNC_X_G = (0.0, MODEL.L / 8)
PITCH = ((0.0, 0.0), (0.3, 0.0), (0.3, MODEL.L / 8))


def _upload(server, rig_id, record, directory) -> int:
    path = directory / f"{record.name}.csv"
    write_measurement(record.measurement, path, "csv")
    r = httpx.post(f"{server}/api/v1/datasets", data={"kind": record.kind, "rig_id": str(rig_id), "name": record.name,
                                                      "meta": json.dumps(jsonable(record.meta))},
                   files={"file": (path.name, path.read_bytes())}, timeout=120)
    assert r.status_code == 201, r.text
    return r.json()["id"]


def _run(server, body) -> int:
    r = httpx.post(f"{server}/api/v1/jobs", json=body, timeout=60)
    assert r.status_code == 202, r.text
    return r.json()["id"]


def _wait(server, job_ids) -> None:
    deadline = time.monotonic() + JOB_TIMEOUT_S
    for job_id in job_ids:
        while (job := httpx.get(f"{server}/api/v1/jobs/{job_id}").json())["status"] not in ("succeeded", "failed", "cancelled"):
            assert time.monotonic() < deadline, job
            time.sleep(0.5)
        assert job["status"] == "succeeded", job["error"]


@pytest.fixture(scope="module")
def bench(server, tmp_path_factory):
    out = tmp_path_factory.mktemp("closed-loop-ui")
    rig = httpx.post(f"{server}/api/v1/rigs", json={"name": "closed-loop ui bench", "parameters": MODEL.to_dict()}).json()
    rng = np.random.default_rng(11)
    sync = [_upload(server, rig["id"], sync_error_run(TRUTH, rng, X_g=x, duration_s=1.0), out) for x in SYNC_X_G]
    pitch = [_upload(server, rig["id"], pitch_error_run(TRUTH, rng, Z_g=z, X_g=x), out) for z, x in PITCH]
    jobs = {"sync_compare": _run(server, {"kind": "sync_compare", "rig_id": rig["id"], "dataset_ids": sync, "params": {}}),
            "pitch_study": _run(server, {"kind": "pitch_study", "rig_id": rig["id"], "dataset_ids": pitch,
                                         "params": {"X_g_values": [0.0], "Z_g_values": [0.0, 0.3]}}),
            "controller_compare": _run(server, {"kind": "controller_compare", "rig_id": rig["id"], "dataset_ids": [],
                                                "params": {"duration_s": 1.0}})}
    _wait(server, jobs.values())
    return {"rig_id": rig["id"], "jobs": jobs, "sync": sync, "pitch": pitch}


def _section(page, kind):
    return page.locator(f'section.comparison[data-kind="{kind}"]')


def _titles(fig) -> list[str]:
    return fig.locator(".g-xtitle, .g-ytitle").all_text_contents()


def test_campaign_page_overlays_pitch_and_synchronous_errors(page, bench, screenshots):
    page.goto(f"/rigs/{bench['rig_id']}/campaign")
    for kind in ("pitch_study", "sync_compare", "controller_compare"):
        page.wait_for_selector(f'section.comparison[data-kind="{kind}"] .views[data-state="drawn"]', timeout=DRAW_TIMEOUT_MS * 3)
        head = _section(page, kind).locator(".card-head a").first
        assert head.get_attribute("href") == f"/jobs/{bench['jobs'][kind]}"

    unfold(page, "section.comparison")  # the tables, the printed tables and the other positions' Fig. 18 are folded
    pitch = _section(page, "pitch_study")
    fig16 = pitch.locator('[data-view="figure-fig16"]')
    names = fig16.locator(".legendtext").all_text_contents()
    assert "simulated, X_g = 0 mm, (l2 - l1)/L = 0" in names and "simulated, X_g = 100 mm, (l2 - l1)/L = 0.25" in names
    assert "measured, X_g = 0 mm, (l2 - l1)/L = 0" in names and "measured, X_g = 100 mm, (l2 - l1)/L = 0.25" in names
    assert "Table 5 as printed, experiment" in names  # the paper's machine: printed points, hidden until clicked
    assert set(_titles(fig16)) == {"centre-of-gravity height Z_g (mm)", "maximum pitch error theta_gx (deg)"}
    table5 = pitch.locator('[data-view="table-table5"]').inner_text()
    for header in ("Height of centre of gravity Z_g (mm)", "Maximum simulated theta_gx (deg)", "Maximum measured theta_gx (deg)",
                   "Relative error (%)", "maximum variation by displacement in x", "maximum variation by height of centre of gravity"):
        assert header in table5
    assert "Table 5 as printed" in pitch.locator('[data-view="table-paper_table5"]').inner_text()
    assert {a.get_attribute("href") for a in pitch.locator(".views a[href^='/datasets/']").all()} == {f"/datasets/{i}" for i in bench["pitch"]}

    sync = _section(page, "sync_compare")
    for ds_id in bench["sync"]:
        fig = sync.locator(f'[data-view="figure-fig18_{ds_id}"]')
        assert set(fig.locator(".legendtext").all_text_contents()) == {"measured", "5-DOF model simulated", "2-DOF model simulated"}
        assert set(_titles(fig)) == {"time (s)", "synchronous error y2 - y1 (µm)"}
        assert fig.locator(".scatterlayer .trace").count() == 3
    table6 = sync.locator('[data-view="table-table6"]').inner_text()
    for header in ("Experimental results (µm)", "5-DOF DCG model (µm)", "Normal 2-DOF model (µm)", "Relative error (%)", "Max", "Avg"):
        assert header in table6
    assert {a.get_attribute("href") for a in sync.locator(".views a[href^='/datasets/']").all()} == {f"/datasets/{i}" for i in bench["sync"]}

    ctl = _section(page, "controller_compare")
    table7 = ctl.locator('[data-view="table-table7"]').inner_text()
    assert "NCCSMC (µm)" in table7 and "CCSMC (µm)" in table7 and "max synchronous error" in table7
    fig = ctl.locator('[data-view="figure-sync"]')
    assert set(fig.locator(".legendtext").all_text_contents()) == {"NCCSMC", "CCSMC"}
    assert set(_titles(fig)) == {"time (s)", "synchronous error y2 - y1 (µm)"}
    shot(page, screenshots, "campaign-closed-loop")


def test_the_exported_campaign_report_draws_the_overlays_offline(browser, server, bench, tmp_path):
    r = httpx.get(f"{server}/rigs/{bench['rig_id']}/campaign/report.html", timeout=120)
    assert r.status_code == 200 and "attachment" in r.headers["content-disposition"] and len(r.content) < 5_000_000
    report = tmp_path / "campaign.html"
    report.write_bytes(r.content)
    context = browser.new_context()
    requests, errors = [], []
    context.route("**/*", lambda route: (requests.append(route.request.url), route.abort()) if not route.request.url.startswith("file:") else route.continue_())
    pg = context.new_page()
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(report.as_uri())
    pg.wait_for_selector("body[data-plots-drawn]", timeout=DRAW_TIMEOUT_MS)
    n = int(pg.locator("body").get_attribute("data-plots-drawn"))
    assert n == 1 + len(bench["sync"]) + 2 and pg.locator(".js-plotly-plot").count() == n  # Fig. 16, Fig. 18 each, Table 7's two
    assert pg.locator(PLOT_TRACE).count() > n
    titles = pg.locator(".g-ytitle").all_text_contents()
    assert "maximum pitch error theta_gx (deg)" in titles and "synchronous error y2 - y1 (µm)" in titles
    text = pg.locator("body").inner_text()
    assert "Table 6's layout" in text and "Table 5's layout" in text and "Table 7's layout" in text
    context.close()
    assert not requests and not errors, (requests, errors)
