"""The result pages an engineer reads first (issue 13, "Result pages"), in a real Chromium against
a real ``ddfs serve`` on SQLite: each plot's traces by name, units on every axis and column,
numbers rounded to their uncertainty (no 15-digit float dumps), and model_update's "Apply as new
rig revision" button creating the revision it links to (with the session's CSRF token when auth
is on)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import httpx
import numpy as np
import pytest

from ddfs.science.dynamics import modes
from ddfs.science.friction_model import StribeckParameters, friction_force
from ddfs.science.presets import paper_preset
from tests.api.helpers import accel_cycles, csv_bytes
from tests.browser.conftest import REPO, VIEWPORT, start_server, stop_server

pytestmark = pytest.mark.browser

DRAW_TIMEOUT_MS = 20_000
JOB_TIMEOUT_MS = 120_000
# A float written out in full: eight or more digits after the point, or nine or more in a row.
FLOAT_DUMP = re.compile(r"\d\.\d{8,}|\d{9,}")
PASSWORD = "a long lab password"


def page_text(page) -> str:
    """The text of the result card's notes and tables, folded tables included (textContent, not
    only what is on screen); the plots' tick labels (which run together in textContent) left out."""
    return page.evaluate("""() => { const box = document.getElementById('job-result').cloneNode(true);
        box.querySelectorAll('.js-plotly-plot').forEach((n) => n.remove());
        return [...box.querySelectorAll('p, td, th, summary, h3, a, button')].map((n) => n.textContent).join(' | '); }""")


def traces(page, view: str) -> list[dict]:
    return page.evaluate(f"() => document.querySelector('[data-view=\"figure-{view}\"]').data"
                         ".map((t) => ({name: t.name, x: t.x, y: t.y, xaxis: t.xaxis}))")


def axis_titles(page, view: str) -> list[str]:
    return page.evaluate(f"() => [...document.querySelectorAll('[data-view=\"figure-{view}\"] .g-xtitle, "
                         f"[data-view=\"figure-{view}\"] .g-ytitle')].map((n) => n.textContent)")


def submit(api: httpx.Client, **body) -> int:
    r = api.post("/jobs", json=body)
    assert r.status_code == 202, r.text
    return r.json()["id"]


def wait_done(api: httpx.Client, job_id: int) -> None:
    """Until the job has ended (polled through the API, for at most JOB_TIMEOUT_MS); it must
    have succeeded."""
    import time
    deadline = time.monotonic() + JOB_TIMEOUT_MS / 1000
    while (job := api.get(f"/jobs/{job_id}").json())["status"] in ("queued", "running"):
        assert time.monotonic() < deadline, f"job {job_id} still {job['status']} after {JOB_TIMEOUT_MS / 1000:.0f} s: {job}"
        time.sleep(0.5)
    assert job["status"] == "succeeded", job


def open_result(page, job_id: int) -> None:
    page.goto(f"/jobs/{job_id}")
    page.wait_for_selector('#job-state[data-status="succeeded"]', timeout=JOB_TIMEOUT_MS)
    page.wait_for_selector("#job-result .js-plotly-plot .scatterlayer .trace", timeout=DRAW_TIMEOUT_MS, state="attached")


# ---------- model_update ----------

def model_update_job(api: httpx.Client) -> tuple[int, int]:
    """A detuned paper rig and the true rig's modes at four configurations: (rig id, job id)."""
    truth = paper_preset()
    rig = api.post("/rigs", json={"name": "detuned", "parameters": {
        **truth.to_dict(), "k_e1": truth.k_e1 * 1.3, "k_e2": truth.k_e2 * 0.8, "k_bx": truth.k_bx * 1.2, "k_bz": truth.k_bz * 0.9}}).json()
    rows = [(m.index, m.frequency_hz, z, x) for z in (0.0, 0.15) for x in (0.0, truth.L / 4) for m in modes(truth, Z_g=z, X_g=x).modes[1:]]
    rows = np.array(rows)
    table = api.post("/datasets", data={"kind": "modal_table"}, files={"file": ("modes.csv", csv_bytes(
        {"mode": rows[:, 0], "frequency": rows[:, 1], "Z_g": rows[:, 2], "X_g": rows[:, 3]}), "text/csv")})
    assert table.status_code == 201, table.text
    return rig["id"], submit(api, kind="model_update", rig_id=rig["id"], dataset_ids=[table.json()["id"]], params={"n_starts": 4})


def apply_and_follow(page, api: httpx.Client, rig_id: int) -> None:
    page.click('[data-action="apply"]')
    done = page.wait_for_selector('a[data-done="apply"]', timeout=DRAW_TIMEOUT_MS)
    assert done.get_attribute("href") == f"/rigs/{rig_id}#revisions" and done.inner_text().endswith("revision 2")
    revisions = api.get(f"/rigs/{rig_id}/revisions").json()
    assert [r["revision"] for r in revisions] == [2, 1]
    page.click('a[data-done="apply"]')
    page.wait_for_url(f"**/rigs/{rig_id}#revisions")


def test_model_update_page_plots_each_configuration_and_applies_a_revision(page, server, screenshots):
    api = httpx.Client(base_url=f"{server}/api/v1", timeout=60)
    rig_id, job_id = model_update_job(api)
    open_result(page, job_id)
    # one panel per configuration, titled by its Z_g and X_g in mm
    titles = page.evaluate("() => [...document.querySelectorAll('[data-view=\"figure-per-configuration\"] .annotation-text')]"
                           ".map((n) => n.textContent)")
    assert titles == ["Z_g = 0 mm, X_g = 0 mm", "Z_g = 0 mm, X_g = 200 mm", "Z_g = 150 mm, X_g = 0 mm", "Z_g = 150 mm, X_g = 200 mm"]
    data = traces(page, "per-configuration")
    assert {t["name"] for t in data} == {"measured", "model before updating", "model after updating"}
    assert {t["xaxis"] for t in data} == {"x", "x2", "x3", "x4"}
    assert min(x for t in data for x in t["x"]) == 1  # modes counted from 1
    titles = axis_titles(page, "per-configuration")
    assert "frequency (Hz)" in titles and "measured mode (–)" in titles
    params = page.inner_text('[data-view="table-parameters"]')
    assert "Change (%)" in params and params.count("N/m") == 4 and "±" in params
    for name in ("k_e1", "k_e2", "k_bx", "k_bz"):
        assert name in params
    pairs = page.evaluate("() => document.querySelector('[data-view=\"table-pairs\"]').textContent")
    assert "Z_g = 150 mm, X_g = 200 mm" in pairs and "Error after (%)" in pairs
    assert not re.search(r"\b0: ", pairs)  # model modes are numbered from 1 too
    assert not FLOAT_DUMP.search(page_text(page)), FLOAT_DUMP.search(page_text(page))
    page.screenshot(path=str(screenshots / "job-model-update.png"), full_page=True)
    apply_and_follow(page, api, rig_id)


@pytest.fixture(scope="module")
def auth_server(tmp_path_factory):
    data_dir = tmp_path_factory.mktemp("ddfs-auth-apply")
    env = {**os.environ, "DDFS_DATABASE_URL": f"sqlite:///{data_dir / 'ddfs.db'}", "DDFS_DATA_DIR": str(data_dir), "DDFS_PASSWORD": PASSWORD}
    subprocess.run([sys.executable, "-m", "ddfs.cli", "user", "add", "erin", "--role", "engineer"], env=env, cwd=REPO,
                   check=True, capture_output=True, timeout=120)
    token = subprocess.run([sys.executable, "-m", "ddfs.cli", "token", "create", "erin", "--scope", "write"], env=env, cwd=REPO,
                           check=True, capture_output=True, text=True, timeout=120).stdout.strip().splitlines()[-1]
    url, proc = start_server(data_dir, env={"DDFS_AUTH": "on"})
    try:
        yield url, token
    finally:
        stop_server(proc)


def test_apply_sends_the_sessions_csrf_token_when_auth_is_on(browser, auth_server):
    url, token = auth_server
    api = httpx.Client(base_url=f"{url}/api/v1", timeout=60, headers={"Authorization": f"Bearer {token}"})
    rig_id, job_id = model_update_job(api)
    wait_done(api, job_id)
    context = browser.new_context(viewport=VIEWPORT, base_url=url)
    pg = context.new_page()
    problems: list[str] = []
    pg.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    pg.on("pageerror", lambda e: problems.append(f"uncaught: {e}"))
    try:
        pg.goto(f"/login?next=/jobs/{job_id}")
        pg.fill("input[name=name]", "erin")
        pg.fill("input[name=password]", PASSWORD)
        pg.click("#login-submit")
        pg.wait_for_url(re.compile(rf"^http://[^/]+/jobs/{job_id}$"))
        open_result(pg, job_id)
        apply_and_follow(pg, api, rig_id)
    finally:
        context.close()
    assert not problems, problems


# ---------- mass_identify ----------

FRICTION = {"F_C": 30.2, "F_S": 117.7, "v_s": 1.22e-3, "F_v": 0.0052, "delta": 2.0}


def accel_run(code: int, mass: float, rng: np.random.Generator) -> bytes:
    """Trapezoidal velocity cycles (+-2 m/s^2, 0.5 s phases) of one axis: force = m a + friction."""
    t, a, v = accel_cycles()
    force = mass * a + friction_force(v, StribeckParameters(**FRICTION)) + rng.normal(0, 0.5, t.size)
    return csv_bytes({"time": t, "axis": np.full(t.size, code), "acceleration": a + rng.normal(0, 0.02, t.size), "velocity": v, "force": force})


def test_mass_identify_page_plots_the_fit_and_rounds_to_the_uncertainty(page, server, screenshots):
    api = httpx.Client(base_url=f"{server}/api/v1", timeout=60)
    rng = np.random.default_rng(7)
    ids = []
    for code, mass in ((1, 526.0), (2, 523.0)):
        r = api.post("/datasets", data={"kind": "accel_run"}, files={"file": (f"accel_y{code}.csv", accel_run(code, mass, rng), "text/csv")})
        assert r.status_code == 201, r.text
        ids.append(r.json()["id"])
    job_id = submit(api, kind="mass_identify", dataset_ids=ids, params={"friction": {"y1": FRICTION, "y2": FRICTION}})
    open_result(page, job_id)
    fit = traces(page, "fit")
    names = [t["name"] for t in fit]
    assert names[0] == "samples fitted, y1" and names[2] == "samples fitted, y2"
    assert re.fullmatch(r"fitted m a \+ offset, y1: m = 52\d\.\d+ ± \d\.\d+ kg", names[1]), names[1]
    # the samples drawn are the constant-acceleration ones: |a| near 2 m/s^2, force ~ m a
    assert 1.8 < max(abs(x) for x in fit[0]["x"]) < 2.2
    assert set(axis_titles(page, "fit")) == {"acceleration (m/s^2)", "drive force minus friction (N)"}
    assert set(axis_titles(page, "phases")) == {"phase (–)", "equivalent mass (kg)"}
    views = page.evaluate("() => [...document.querySelectorAll('#job-result [data-view]')].map((n) => n.dataset.view)")
    assert len(views) == len(set(views)) and views.count("figure-fit") == 1  # each figure once
    masses = page.inner_text('[data-view="table-masses"]')
    assert "Mass ± std. error (kg)" in masses and re.search(r"52\d\.\d+ ± \d\.\d+", masses)
    assert not FLOAT_DUMP.search(page_text(page)), FLOAT_DUMP.search(page_text(page))
    page.screenshot(path=str(screenshots / "job-mass-identify.png"), full_page=True)


# ---------- friction_fit ----------

def friction_raw_run(seed: int = 3) -> bytes:
    """Constant-velocity plateaus at 12 speeds each way, reached by +-550 N acceleration phases;
    the friction falls slightly with speed (F_v = -1 N s/m), so the fit's F_v sits on its bound 0."""
    p = StribeckParameters(F_C=30.0, F_S=110.0, v_s=1.5e-3, F_v=-1.0)
    rng = np.random.default_rng(seed)
    fs = 1000.0
    ts, vs, fs_ = [], [], []
    t0, v_prev = 0.0, 0.0
    for speed in np.geomspace(5e-4, 0.2, 12):
        for v in (speed, -speed):
            ramp = np.arange(0, 0.1, 1 / fs)
            ts.append(t0 + ramp), vs.append(v_prev + (v - v_prev) * ramp / 0.1), fs_.append(np.full(ramp.size, 550.0 * np.sign(v - v_prev)))
            flat = np.arange(0, 0.5, 1 / fs)
            ts.append(t0 + 0.1 + flat), vs.append(np.full(flat.size, v))
            fs_.append(friction_force(np.full(flat.size, v), p) + rng.normal(0, 0.3, flat.size))
            t0, v_prev = t0 + 0.6, v
    t, v, f = map(np.concatenate, (ts, vs, fs_))
    return csv_bytes({"time": t, "axis": np.ones(t.size), "velocity": v, "force": f})


def test_friction_page_plots_the_plateaus_scaled_to_the_friction_and_warns_of_f_v(page, server, screenshots):
    api = httpx.Client(base_url=f"{server}/api/v1", timeout=60)
    ds = api.post("/datasets", data={"kind": "friction"}, files={"file": ("raw-run.csv", friction_raw_run(), "text/csv")})
    assert ds.status_code == 201, ds.text
    job_id = submit(api, kind="friction_fit", dataset_ids=[ds.json()["id"]])
    open_result(page, job_id)
    fit = {t["name"]: t for t in traces(page, "fit")}
    points = fit["points fitted, y1"]
    assert len(points["y"]) == 24 and max(abs(y) for y in points["y"]) < 120  # plateau means, not the 550 N ramps
    top = page.evaluate("() => document.querySelector('[data-view=\"figure-fit\"]').layout.yaxis.range[1]")
    assert 110 < top < 150  # the axis is scaled to the friction
    assert set(axis_titles(page, "fit")) == {"velocity (m/s)", "friction force (N)"}
    assert set(axis_titles(page, "stribeck")) == {"speed |v| (m/s)", "friction force |F| (N)"}
    assert {"points fitted, y1", "fitted eq. 20, y1"} <= {t["name"] for t in traces(page, "stribeck")}
    notes = page.inner_text("#job-result")
    assert re.search(r"y1: F_v sits on its bound .* is wider than its value", notes)
    table = page.inner_text('[data-view="table-parameters"]')
    assert "Value ± std. error" in table and "N s/m" in table and "not determined" in table
    assert not FLOAT_DUMP.search(page_text(page)), FLOAT_DUMP.search(page_text(page))
    page.screenshot(path=str(screenshots / "job-friction-raw.png"), full_page=True)


# ---------- Table 3 ----------

def test_table3_labels_what_it_compares_and_gives_errors_in_percent(page, server):
    rig = httpx.post(f"{server}/api/v1/rigs/presets/paper", timeout=60).json()
    job_id = submit(httpx.Client(base_url=f"{server}/api/v1", timeout=60), kind="modal_analysis", rig_id=rig["id"])
    page.goto(f"/jobs/{job_id}")
    page.wait_for_selector('[data-view="table-table3"]', timeout=JOB_TIMEOUT_MS)
    text = page.inner_text('[data-view="table-table3"]')
    assert "table4_measured" not in text and "Measured (Table 4)" not in text
    for header in ("Table 3 (paper's model) (Hz)", "This rig vs Table 3 (%)", "Table 4 row (same predicted Hz)",
                   "Table 4 measured (paper's rig) (Hz)", "This rig vs Table 4 measured (%)", "Paper's model vs Table 4 measured (printed) (%)"):
        assert header in text, header
    w4 = next(line for line in text.splitlines() if line.startswith("w_4"))
    assert "high-order torsion" in w4 and "Pitch (its name)" in w4 and "284.4" in w4
    assert not FLOAT_DUMP.search(text)


# ---------- tables without server-rounded cells ----------

def test_the_page_prints_the_text_the_server_sends_for_each_number(page):
    """The browser never rounds: a view's table sends each number as a cell {value, text} made by
    ddfs.pages.figures.numbers, and the page prints the text (a stiffness of 1.1126e8 N/m is
    111.3e6, never 111260000 nor the 1e7 threshold of a second formatter), while the CSV keeps
    the exact value."""
    from ddfs.pages.figures.numbers import significant
    from ddfs.pages.figures.spec import Column, Table, Views

    values = [111256022.4, 293702980.5, 1234567, 0.0012212, 30.204, 1.4863e-21, -0.000052, 2597]
    views = Views(tables=[Table(id="numbers", title="numbers", columns=[Column(key="x", label="x", unit="N/m", digits=4)],
                                rows=[{"x": v} for v in values])]).model_dump(mode="json")
    page.goto("/jobs")
    shown = page.evaluate("""async (views) => { const { renderViews } = await import('/static/js/views.js');
        const box = document.createElement('div'); document.body.append(box); await renderViews(box, views);
        return [...box.querySelectorAll('[data-view="table-numbers"] tbody td')].map((td) => [td.textContent, td.dataset.value]); }""", views)
    assert [text for text, _ in shown] == [significant(v, 4) for v in values]
    assert [float(exact) for _, exact in shown] == values
