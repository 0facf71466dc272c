"""End-to-end: the dashboard in headless Chromium against a real ``ddfs serve``.

Each test saves a screenshot of the page it checks under ``test-output/screenshots/``.
"""

from __future__ import annotations


import httpx
import numpy as np
import pytest


pytestmark = pytest.mark.browser

# Generous waits: the two CPU cores are shared with other work.
DRAW_TIMEOUT_MS = 20_000
JOB_TIMEOUT_MS = 60_000
PLOT_TRACE = ".js-plotly-plot .scatterlayer .trace"


def sweep_csv(n: int = 4000, fs: float = 1000.0) -> str:
    """A sweep-sine record: time (s), force (N) and acceleration (m/s^2) with a units row."""
    t = np.arange(n) / fs
    force = np.sin(2 * np.pi * (5 + 20 * t) * t)
    accel = 0.3 * np.sin(2 * np.pi * (5 + 20 * t) * t - 0.4)
    rows = "\n".join(f"{a:.6f},{b:.6f},{c:.6f}" for a, b, c in zip(t, force, accel))
    return f"time,force,accel\ns,N,m/s^2\n{rows}\n"


def frf_csv() -> str:
    """One single-degree-of-freedom accelerance FRF (20 Hz, 2 % damping) with coherence."""
    f = np.linspace(1, 100, 400)
    w, wn, zeta = 2 * np.pi * f, 2 * np.pi * 20.0, 0.02
    h = -(w**2) / (wn**2 - w**2 + 2j * zeta * wn * w)
    coh = 1 - 0.2 * np.exp(-((f - 20) / 3) ** 2)
    rows = "\n".join(f"{a:.4f},{b.real:.6e},{b.imag:.6e},{c:.4f}" for a, b, c in zip(f, h, coh))
    return f"frequency,H_re,H_im,coherence\n{rows}\n"


def upload(server: str, name: str, text: str, kind: str, **form) -> dict:
    r = httpx.post(f"{server}/api/v1/datasets", files={"file": (name, text.encode(), "text/csv")}, data={"kind": kind, **form})
    assert r.status_code == 201, r.text
    return r.json()


def paper_rig(server: str) -> dict:
    r = httpx.post(f"{server}/api/v1/rigs/presets/paper", timeout=60)  # the first one fits the preset: seconds on a loaded machine
    assert r.status_code == 201, r.text
    return r.json()


def shot(page, screenshots, name: str) -> None:
    page.screenshot(path=str(screenshots / f"{name}.png"), full_page=True)


def test_upload_by_drag_and_drop_is_previewed_kept_and_listed(page, screenshots):
    page.goto("/datasets")
    page.select_option("#upload-kind", "sweep_sine")
    page.fill("#upload-tags", "e2e, drop")
    page.fill("#upload-zg", "0.15")
    # A real drop event carrying a DataTransfer with one File, as the browser makes on a drop.
    page.evaluate(
        """(text) => {
            const dt = new DataTransfer();
            dt.items.add(new File([text], "dropped-sweep.csv", { type: "text/csv" }));
            const zone = document.getElementById("dropzone");
            zone.dispatchEvent(new DragEvent("dragover", { dataTransfer: dt, bubbles: true, cancelable: true }));
            zone.dispatchEvent(new DragEvent("drop", { dataTransfer: dt, bubbles: true, cancelable: true }));
        }""",
        sweep_csv(),
    )
    item = page.locator('.upload-item[data-file="dropped-sweep.csv"]')
    item.locator(".preview table").first.wait_for(timeout=DRAW_TIMEOUT_MS)
    assert item.get_attribute("data-state") == "preview"
    preview = item.locator(".preview").inner_text()
    assert "accel" in preview and "m/s^2" in preview and "4000" in preview  # channel, unit, length
    assert "First 5 rows" in preview, preview
    shot(page, screenshots, "datasets-upload-preview")
    item.get_by_role("button", name="Keep").click()
    assert item.get_attribute("data-state") == "kept"
    table = page.locator("#ds-table table")
    table.get_by_role("link", name="dropped-sweep.csv").wait_for(timeout=DRAW_TIMEOUT_MS)
    row = table.locator("tr", has_text="dropped-sweep.csv").inner_text()
    assert "sweep_sine" in row and "0.15" in row and "e2e" in row
    shot(page, screenshots, "datasets")


def test_discard_deletes_the_uploaded_dataset(page, server):
    page.goto("/datasets")
    page.select_option("#upload-kind", "sweep_sine")
    page.set_input_files("#upload-input", files=[{"name": "discard-me.csv", "mimeType": "text/csv", "buffer": sweep_csv(200).encode()}])
    item = page.locator('.upload-item[data-file="discard-me.csv"]')
    item.get_by_role("button", name="Discard").click(timeout=DRAW_TIMEOUT_MS)
    page.wait_for_selector('.upload-item[data-file="discard-me.csv"][data-state="discarded"]', timeout=DRAW_TIMEOUT_MS)
    names = [d["name"] for d in httpx.get(f"{server}/api/v1/datasets", params={"q": "discard-me"}).json()["items"]]
    assert names == []


def test_a_bad_file_gets_the_servers_message_next_to_it(page, screenshots):
    page.expected_statuses = {422}  # the rejection itself; Chromium logs it as a console error
    page.goto("/datasets")
    page.select_option("#upload-kind", "sweep_sine")
    page.set_input_files("#upload-input", files=[{"name": "no-time.csv", "mimeType": "text/csv", "buffer": b"foo,bar\n1,2\n3,4\n"}])
    item = page.locator('.upload-item[data-file="no-time.csv"]')
    error = item.locator(".error")
    error.wait_for(timeout=DRAW_TIMEOUT_MS)
    assert item.get_attribute("data-state") == "rejected"
    text = error.inner_text()
    assert "Missing column" in text and "'time' is required" in text and "foo, bar" in text
    shot(page, screenshots, "datasets-rejected")


def test_dataset_page_draws_channels_and_refetches_on_zoom(page, server, screenshots):
    ds = upload(server, "bench-sweep.csv", sweep_csv(), "sweep_sine", tags="e2e", meta='{"Z_g": 0.1, "inputs": ["force"], "outputs": ["accel"]}')
    page.goto(f"/datasets/{ds['id']}")
    page.wait_for_selector(PLOT_TRACE, timeout=DRAW_TIMEOUT_MS)
    assert page.locator(PLOT_TRACE).count() == 2  # force and accel; time is the abscissa
    titles = page.locator(".js-plotly-plot .g-ytitle, .js-plotly-plot .g-y2title").all_text_contents()
    assert "force (N)" in titles and "accel (m/s^2)" in titles
    assert page.locator(".js-plotly-plot .g-xtitle").text_content() == "time (s)"
    plot = '#dataset-views [data-view="figure-time"]'
    with page.expect_response(lambda r: "/figures?" in r.url and "x_min=" in r.url) as zoomed:
        page.evaluate("(s) => Plotly.relayout(document.querySelector(s), {'xaxis.range': [1.0, 1.5]})", plot)
    assert zoomed.value.ok
    page.wait_for_function("(s) => document.querySelector(s + ' + p').textContent.includes('all shown')", arg=plot, timeout=DRAW_TIMEOUT_MS)
    shot(page, screenshots, "dataset")  # docs/screenshot-dataset.png: a demo sync_error run page, taken by hand from `ddfs demo`
    # the metadata form saves through PATCH
    page.fill("#meta-form input[name=name]", "renamed sweep")
    page.click("#meta-form button[type=submit]")
    page.wait_for_selector("#meta-status.ok", timeout=DRAW_TIMEOUT_MS)
    assert httpx.get(f"{server}/api/v1/datasets/{ds['id']}").json()["name"] == "renamed sweep"


def test_frf_dataset_is_a_bode_plot_with_coherence(page, server, screenshots):
    ds = upload(server, "frf.csv", frf_csv(), "frf")
    page.goto(f"/datasets/{ds['id']}")
    page.wait_for_selector(PLOT_TRACE, timeout=DRAW_TIMEOUT_MS)
    assert page.locator(PLOT_TRACE).count() == 3  # magnitude, phase, coherence
    ytitles = " ".join(page.locator(".js-plotly-plot .g-ytitle, .js-plotly-plot .g-y2title, .js-plotly-plot .g-y3title").all_text_contents())
    assert "dB" in ytitles and "phase (deg)" in ytitles and "coherence" in ytitles
    shot(page, screenshots, "dataset-frf")


def test_overview_and_rig_page(page, server, screenshots):
    rig = paper_rig(server)
    page.goto("/")
    assert page.title() == "Overview · DDFS Lab"
    page.get_by_role("link", name=rig["name"]).first.wait_for()
    shot(page, screenshots, "overview")
    page.goto(f"/rigs/{rig['id']}", wait_until="domcontentloaded")
    # the sweeps and the modes table first; the 3-D mode shape once they are drawn (its full Plotly bundle is asked for then)
    page.wait_for_selector(f'[data-view="figure-sweep_Z_g"]{PLOT_TRACE}', timeout=DRAW_TIMEOUT_MS, state="attached")  # a flat line has an empty box
    page.wait_for_selector("#modes-table table", timeout=DRAW_TIMEOUT_MS)
    page.wait_for_selector("#mode-shape.js-plotly-plot .gl-container", state="attached", timeout=3 * DRAW_TIMEOUT_MS)
    assert "48.4" in page.inner_text("#modes-table")  # the preset's low-order torsion, Hz
    page.get_by_role("heading", name="Against the paper's Table 3").wait_for(timeout=DRAW_TIMEOUT_MS)
    assert "51.7" in page.inner_text("#modes-table")  # Table 4's measured low-order torsion, Hz
    # change one parameter: a new revision, and the diff names it
    k = rig["parameters"]["k_e1"]
    page.fill("#p-k_e1", str(k * 1.1))
    page.fill("#rig-note", "e2e: stiffer screw 1")
    page.click("#rig-form button[type=submit]")
    page.wait_for_selector("#rig-status.ok", timeout=DRAW_TIMEOUT_MS)
    page.locator("#rev-diff td", has_text="k_e1").wait_for(timeout=DRAW_TIMEOUT_MS)
    assert "+10" in page.locator("#rev-diff tr", has_text="k_e1").inner_text()
    # a rejected value shows the server's message next to the field
    page.expected_statuses = page.expected_statuses | {422}
    page.fill("#p-m_s", "-5")
    page.click("#rig-form button[type=submit]")
    page.locator("#e-m_s").wait_for(timeout=DRAW_TIMEOUT_MS)
    assert page.locator("#e-m_s").inner_text().strip()
    shot(page, screenshots, "rig")


def test_modal_analysis_job_runs_to_success(page, server, screenshots):
    rig = paper_rig(server)
    page.goto("/jobs?kind=modal_analysis")
    page.wait_for_selector("#job-form:not([hidden])", timeout=DRAW_TIMEOUT_MS)
    page.select_option("#param-rig_id", str(rig["id"]))
    shot(page, screenshots, "jobs")
    page.click("#job-submit")
    page.wait_for_url("**/jobs/*", timeout=DRAW_TIMEOUT_MS)
    page.wait_for_selector('#job-state[data-status="succeeded"]', timeout=JOB_TIMEOUT_MS)
    page.wait_for_selector("#job-result table", timeout=DRAW_TIMEOUT_MS)
    assert "Hz" in page.locator("#job-result table").first.inner_text()
    # the server-built bar chart of the frequencies and the Table 3 comparison, drawn by views.js
    page.wait_for_selector('[data-view="figure-frequencies"].js-plotly-plot .barlayer .trace', timeout=DRAW_TIMEOUT_MS, state="attached")
    assert page.locator('[data-view="figure-frequencies"] .g-ytitle').text_content() == "natural frequency (Hz)"
    table3 = page.inner_text('[data-view="table-table3"]')
    assert "51.7" in table3 and "0.994" in table3  # Table 4's measurement and the MAC of w_4
    shot(page, screenshots, "job-result")


def test_friction_result_draws_both_sides_of_an_asymmetric_fit(page, server, screenshots):
    from ddfs.science.friction_model import StribeckParameters, friction_force

    speeds = np.geomspace(2e-4, 0.2, 30)
    pos, neg = StribeckParameters(F_C=30.0, F_S=110.0, v_s=1.5e-3, F_v=100.0), StribeckParameters(F_C=22.0, F_S=80.0, v_s=1.5e-3, F_v=100.0)
    v = np.concatenate([speeds, -speeds])
    f = np.concatenate([friction_force(speeds, pos), friction_force(-speeds, neg)])
    ds = upload(server, "friction.csv", "axis,velocity,force\n" + "\n".join(f"1,{a:.8g},{b:.8g}" for a, b in zip(v, f)) + "\n", "friction")
    job = httpx.post(f"{server}/api/v1/jobs", json={"kind": "friction_fit", "dataset_ids": [ds["id"]], "params": {"asymmetric": True}}).json()
    page.goto(f"/jobs/{job['id']}")
    page.wait_for_selector('#job-state[data-status="succeeded"]', timeout=JOB_TIMEOUT_MS)
    plot = '[data-view="figure-fit"].js-plotly-plot'
    page.wait_for_selector(f"{plot} .scatterlayer .trace", timeout=DRAW_TIMEOUT_MS, state="attached")
    names = page.evaluate(f"() => document.querySelector('{plot}').data.map((t) => t.name)")
    assert {"points fitted, y1", "fitted eq. 20, y1 positive", "fitted eq. 20, y1 negative"} <= set(names)
    assert page.locator(f"{plot} .g-xtitle").text_content() == "velocity (m/s)"
    table = page.locator('[data-view="table-parameters"]')
    assert "y1 positive" in table.inner_text()  # the summary rows; the negative side is one click away
    table.locator("button.show-rows").click()
    assert "y1 negative" in table.inner_text()
    assert page.locator(f"{plot} .modebar-btn[data-title='Download plot as SVG']").count() == 1
    shot(page, screenshots, "job-friction")


def test_modal_extract_diagram_picks_poles_into_a_new_job(page, server, screenshots):
    """Issue 12: the diagram's poles are clicked, then LSFD runs on exactly those as a new job."""
    ds = upload(server, "sdof-picking.csv", frf_csv(), "frf")
    r = httpx.post(f"{server}/api/v1/jobs", json={"kind": "modal_extract", "dataset_ids": [ds["id"]],
                                                  "params": {"f_min": 5, "f_max": 90, "max_order": 24}}, timeout=30)
    assert r.status_code == 202, r.text
    first = r.json()["id"]
    page.goto(f"/jobs/{first}")
    page.wait_for_selector('#job-state[data-status="succeeded"]', timeout=JOB_TIMEOUT_MS)
    page.wait_for_selector("#pole-picking", timeout=DRAW_TIMEOUT_MS)
    # Plotly's own click event on the first pole of the diagram (what a mouse click on it emits).
    page.evaluate("""() => { const gd = [...document.querySelectorAll('#job-result .js-plotly-plot')]
            .find((g) => g.data.some((d) => d.customdata && d.customdata.length));
        const t = gd.data.find((d) => d.customdata && d.customdata.length);
        gd.emit('plotly_click', { points: [{ x: t.x[0], y: t.y[0], customdata: t.customdata[0] }] }); }""")
    page.wait_for_selector("#picked-poles li", timeout=DRAW_TIMEOUT_MS)
    shot(page, screenshots, "modal-extract-picking")
    page.click("#run-picked")
    page.wait_for_url(lambda url: url.rstrip("/").split("/")[-1] not in ("", str(first)), timeout=DRAW_TIMEOUT_MS)
    page.wait_for_selector('#job-state[data-status="succeeded"]', timeout=JOB_TIMEOUT_MS)
    page.wait_for_selector(f'#job-result a[href="/jobs/{first}"]', timeout=DRAW_TIMEOUT_MS)
    new_id = int(page.url.rstrip("/").split("/")[-1])
    job = httpx.get(f"{server}/api/v1/jobs/{new_id}", timeout=30).json()
    assert job["params"]["from_job_id"] == first and len(job["params"]["poles"]) == 1
    assert job["result"]["stabilisation"]["selection"] == "picked"
    shot(page, screenshots, "modal-extract-picked")
