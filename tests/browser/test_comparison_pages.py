"""End-to-end: the model-against-bench pages in headless Chromium against a real ``ddfs serve``:
a rig's campaign page with its modal comparison (trend, MAC and FRF overlay figures, traces
named, units on every axis), the paper page, and the exported HTML report opened with every
network request refused."""

from __future__ import annotations

import json
import time

import httpx
import pytest

from tests.browser.conftest import unfold
from tests.browser.test_dashboard import DRAW_TIMEOUT_MS, PLOT_TRACE, shot
from tests.jobs.test_modal_compare import hammer_uff_files
from tests.science.dynamics.rigs import rig as make_rig

pytestmark = pytest.mark.browser

JOB_TIMEOUT_S = 180
TRUTH = make_rig()
CONFIGS = ((0.0, 0.0), (0.3, TRUTH.L / 2))


@pytest.fixture(scope="module")
def campaign(server, tmp_path_factory):
    """A rig (a perturbed revision of the truth) with hammer records, and a finished modal_compare job."""
    out = tmp_path_factory.mktemp("hammer-ui")
    rig = httpx.post(f"{server}/api/v1/rigs", json={"name": "ui bench", "parameters": TRUTH.with_changes(k_e1=TRUTH.k_e1 * 1.3).to_dict()}).json()
    ids = []
    for path, meta in hammer_uff_files(TRUTH, CONFIGS, out, seed=4):
        r = httpx.post(f"{server}/api/v1/datasets", data={"kind": "hammer", "rig_id": rig["id"], "meta": json.dumps(meta)},
                       files={"file": (path.name, path.read_bytes())}, timeout=60)
        assert r.status_code == 201, r.text
        ids.append(r.json()["id"])
    r = httpx.post(f"{server}/api/v1/jobs", json={"kind": "modal_compare", "rig_id": rig["id"], "dataset_ids": ids, "params": {
        "extract": {"f_min": 20.0, "f_max": 450.0, "frf": {"block_length_s": 1.0}}, "fit_on": [{"Z_g": 0.0, "X_g": 0.0}], "n_starts": 3}})
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    deadline = time.monotonic() + JOB_TIMEOUT_S
    while (job := httpx.get(f"{server}/api/v1/jobs/{job_id}").json())["status"] not in ("succeeded", "failed"):
        assert time.monotonic() < deadline, job
        time.sleep(0.5)
    assert job["status"] == "succeeded", job["error"]
    return {"rig_id": rig["id"], "job_id": job_id}


def _figure(page, view_id: str):
    return page.locator(f'[data-view="figure-{view_id}"]')


def test_campaign_page_draws_the_comparison_with_names_and_units(page, campaign, screenshots):
    page.goto(f"/rigs/{campaign['rig_id']}/campaign")
    views = page.locator('section.comparison[data-kind="modal_compare"] .views')
    page.wait_for_selector('section.comparison[data-kind="modal_compare"] .views[data-state="drawn"]', timeout=DRAW_TIMEOUT_MS * 3)
    # the page opens with the frequencies over Z_g per X_g; the trends, MAC matrices, FRF overlays and tables are folded
    lead = views.locator('[data-view="figure-frequencies_Z_g"]')
    assert {"centre-of-gravity height Z_g (mm)", "natural frequency (Hz)"} <= set(lead.locator(".g-xtitle, .g-ytitle").all_text_contents())
    assert views.locator('[data-view^="figure-trend_Z_g"]').count() == 0
    unfold(page, 'section.comparison[data-kind="modal_compare"]')
    trend = views.locator('[data-view^="figure-trend_Z_g"]').first
    names = trend.locator(".legendtext").all_text_contents()
    assert "measured" in names and any(n.startswith("5-DOF model") for n in names) and any(n.startswith("2-DOF model") for n in names)
    titles = trend.locator(".g-xtitle, .g-ytitle").all_text_contents()
    assert "centre-of-gravity Z_g (mm)" in titles and "natural frequency (Hz)" in titles
    assert trend.locator(".scatterlayer .trace").count() >= 5
    frf = views.locator('[data-view^="figure-frf_"]').first
    frf_names = frf.locator(".legendtext").all_text_contents()
    assert {"measured", "coherence", "identified modes"} <= set(frf_names)
    frf_titles = frf.locator(".g-xtitle, .g-ytitle, .g-y2title, .g-y3title").all_text_contents()
    assert "frequency (Hz)" in frf_titles and "phase (deg)" in frf_titles and any("m/(N s^2)" in t for t in frf_titles)
    mac = views.locator('[data-view^="figure-mac_"]').first
    assert mac.locator(".scatterlayer .trace").count() == 2
    table = views.locator('[data-view^="table-table4_paper"]').first.inner_text()
    assert "Relative error (%)" in table and "Experiment natural frequency (Hz)" in table
    assert "held out" in views.locator('[data-view="table-prediction_summary"]').inner_text()
    shot(page, screenshots, "campaign")


def test_the_exported_report_opens_offline_and_draws_its_plots(browser, server, campaign, tmp_path):
    r = httpx.get(f"{server}/jobs/{campaign['job_id']}/report.html", timeout=60)
    assert r.status_code == 200 and "attachment" in r.headers["content-disposition"]
    assert len(r.content) < 5_000_000
    report = tmp_path / "report.html"
    report.write_bytes(r.content)
    context = browser.new_context()
    requests = []
    # nothing may be fetched: every request except the file itself is recorded and refused
    context.route("**/*", lambda route: (requests.append(route.request.url), route.abort()) if not route.request.url.startswith("file:") else route.continue_())
    pg = context.new_page()
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(report.as_uri())
    pg.wait_for_selector("body[data-plots-drawn]", timeout=DRAW_TIMEOUT_MS)
    n = int(pg.locator("body").get_attribute("data-plots-drawn"))
    assert n >= 4 and pg.locator(".js-plotly-plot").count() == n
    assert pg.locator(PLOT_TRACE).count() > n
    assert "natural frequency (Hz)" in pg.locator(".g-ytitle").all_text_contents()
    assert "Relative error (%)" in pg.locator("table").first.inner_text() or "Max error (%)" in pg.locator("table").first.inner_text()
    context.close()
    assert not requests and not errors, (requests, errors)
    csv = httpx.get(f"{server}/jobs/{campaign['job_id']}/tables/summary.csv")
    assert csv.status_code == 200 and csv.text.splitlines()[0].startswith("Model")


def test_paper_page_shows_every_table_and_the_figure(page, screenshots):
    page.goto("/paper")
    page.wait_for_selector('#paper-status[data-state="ready"]', timeout=DRAW_TIMEOUT_MS * 6)
    text = page.locator("#paper-views").inner_text()
    for title in ("Table 3", "Table 4", "Figs. 10-12", "Table 5", "Table 6", "Table 7", "Not in the paper"):
        assert title in text
    # Tables 5-7: simulated beside the printed values, their printed ratios recomputed apart, then the
    # evidence on NCCSMC and the calibration study, each said to be no reproduction
    assert "Table 6 beside a simulation (not a reproduction)" in text and "Printed ratio, recomputed" in text
    assert "coincidence of Table 2's motor damping" in page.inner_text('[data-view="table-nccsmc_damping"]')
    compliance = page.inner_text('[data-view="table-pid_compliance"]')
    assert "nm/N" in compliance and "barely depends on the gains" in compliance
    for table in ("5", "6", "7"):
        block = page.inner_text(f'[data-view="table-calibration_table_{table}"]')
        assert f"Table {table} calibrated, not reproduced" in block and "Calibrated / printed" in block
    assert " um " not in text and "reproduced by the model" in page.inner_text("main")
    fig = page.locator('[data-view="figure-figs_10_12"]')
    names = fig.locator(".legendtext").all_text_contents()
    assert "printed model end points (section 3.2)" in names and "printed experiment end points (section 3.2)" in names
    assert "centre-of-gravity height Z_g (mm)" in fig.locator(".g-xtitle").all_text_contents()
    shot(page, screenshots, "paper")
