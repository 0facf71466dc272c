"""The jobs UI as an engineer uses it: the dataset picker, the parameter form, a job page watched
live until its job ends, and the datasets list of many-channel FRFs."""

from __future__ import annotations

import os
import re
from contextlib import contextmanager

import httpx

http = httpx.Client(timeout=60)  # the two cores are shared: a preset call can take seconds
import pytest

from tests.browser.conftest import VIEWPORT, start_server, stop_server

pytestmark = pytest.mark.browser

WAIT_MS = 20_000


def _upload(server: str, name: str, text: str, kind: str, **form) -> dict:
    r = http.post(f"{server}/api/v1/datasets", files={"file": (name, text.encode(), "text/csv")}, data={"kind": kind, **form})
    assert r.status_code == 201, r.text
    return r.json()


def _friction_points(n: int = 12) -> str:
    rows = [f"y1,{v:.4g},{30 + 200 * v:.4g}" for v in [0.001 * (k + 1) for k in range(n)]]
    return "axis,velocity,force\n" + "\n".join(rows) + "\n"


def _frf_with_channels(n_channels: int) -> str:
    head = ["frequency"] + [f"acc_{k}__f_{part}" for k in range(n_channels) for part in ("re", "im")]
    rows = [",".join([f"{f:.1f}"] + ["0.1"] * (2 * n_channels)) for f in range(1, 20)]
    return ",".join(head) + "\n" + "\n".join(rows) + "\n"


def test_dataset_picker_is_a_filterable_table_and_sets_the_rig(page, server):
    rig = http.post(f"{server}/api/v1/rigs/presets/paper", params={"name": "picker rig"}).json()
    a = _upload(server, "picker-alpha.csv", _friction_points(), "friction", rig_id=str(rig["id"]), meta='{"Z_g": 0.15, "X_g": 0.0}')
    b = _upload(server, "picker-beta.csv", _friction_points(14), "friction")
    page.goto("/jobs?kind=friction_fit")
    table = page.locator("#dataset-pick-table")
    table.wait_for(timeout=WAIT_MS)
    headers = table.locator("thead th").all_inner_texts()
    assert headers[:6] == ["Use", "Id", "Name", "Kind", "Z_g (m)", "X_g (m)"] and "Created (UTC)" in headers
    row_a = table.locator("tbody tr", has_text="picker-alpha.csv")
    assert "0.15" in row_a.inner_text() and row_a.locator("input[type=checkbox]").count() == 1
    page.fill("#dataset-filter", "beta")
    assert row_a.is_hidden() and table.locator("tbody tr", has_text="picker-beta.csv").is_visible()
    page.fill("#dataset-filter", "")
    row_a.locator("input").check()
    page.fill("#dataset-filter", "beta")
    assert row_a.is_visible()  # a picked dataset stays in sight
    page.click("#job-submit")
    page.wait_for_url("**/jobs/*", timeout=WAIT_MS)
    job_id = int(page.url.rsplit("/", 1)[1])
    job = http.get(f"{server}/api/v1/jobs/{job_id}").json()
    assert job["dataset_ids"] == [a["id"]] and job["rig_id"] == rig["id"]  # the dataset's rig
    assert b["id"] not in job["dataset_ids"]


def test_the_form_of_a_kind_that_takes_its_rigs_runs_says_so(page, server):
    """controller_tune takes the rig's measured sync_error runs when none are picked: its form says
    it (from the kinds listing's rig_measurements); a kind that does not take them says nothing."""
    page.goto("/jobs?kind=controller_tune")
    hint = page.locator("#job-datasets [data-hint=rig-measurements]")
    hint.wait_for(timeout=WAIT_MS)
    assert "takes the rig's sync_error runs when none are chosen" in hint.inner_text()
    assert "at most 20" in hint.inner_text()
    page.goto("/jobs?kind=sync_compare")
    page.locator("#job-datasets .dataset-picker").wait_for(timeout=WAIT_MS)
    assert page.locator("#job-datasets [data-hint=rig-measurements]").count() == 0


def test_parameter_labels_are_whole_and_name_their_unit_once(page, server):
    page.goto("/jobs?kind=frf_estimate")
    page.locator("#job-params .param").first.wait_for(timeout=WAIT_MS)
    for row in page.locator("#job-params .param").all():
        label = row.locator("label")
        assert label.evaluate("(n) => n.scrollWidth <= n.clientWidth + 1"), label.inner_text()  # nothing cut off
        unit = row.locator(".unit").inner_text().strip()
        if unit:
            assert f"({unit})" not in label.inner_text()  # the unit column names it; the label does not repeat it


def test_the_shape_tests_min_mpc_is_a_field_of_the_modal_extract_form_refused_outside_0_to_1(page, server):
    """min_mpc (the shape test's threshold, mode_confirmation.MIN_MPC) in the job form: at its default,
    dimensionless (no unit), with its help from the schema. 1.5 comes back as the server's 422 in that
    field's slot and nothing is stored; 0.3 is sent and stored with the job."""
    _upload(server, "mpc-form-frf.csv", _frf_with_channels(3), "frf")
    jobs = lambda: http.get(f"{server}/api/v1/jobs", params={"kind": "modal_extract"}).json()["total"]  # noqa: E731
    before = jobs()
    page.expected_statuses.add(422)  # the refusal of 1.5, provoked on purpose
    page.goto("/jobs?kind=modal_extract")
    field = page.locator("#param-min_mpc")
    field.wait_for(timeout=WAIT_MS)
    assert field.input_value() == "0.5"
    assert page.locator('#job-params .param[data-path="min_mpc"] > .unit').inner_text().strip() == ""
    help_text = page.locator("#param-min_mpc-help").inner_text()
    assert "MPC" in help_text and "non-proportional damping" in help_text and "0 switches the test off" in help_text
    page.locator("#dataset-pick-table tbody tr", has_text="mpc-form-frf.csv").locator("input[type=checkbox]").check()
    field.fill("1.5")
    page.click("#job-submit")
    page.wait_for_selector("#param-min_mpc-error:has-text('less than or equal to 1')", timeout=WAIT_MS)
    assert "min_mpc" in page.locator("#job-error").inner_text()
    assert page.url.endswith("/jobs?kind=modal_extract") and jobs() == before
    field.fill("0.3")
    page.click("#job-submit")
    page.wait_for_url("**/jobs/*", timeout=WAIT_MS)
    job = http.get(f"{server}/api/v1/jobs/{int(page.url.rsplit('/', 1)[1])}").json()
    assert job["kind"] == "modal_extract" and job["params"]["min_mpc"] == 0.3 and jobs() == before + 1


def test_datasets_list_shows_a_channel_count_that_expands(page, server):
    _upload(server, "many-channels-frf.csv", _frf_with_channels(40), "frf")
    page.goto("/datasets?q=many-channels")
    row = page.locator("#ds-table tr", has_text="many-channels-frf.csv")
    row.wait_for(timeout=WAIT_MS)
    cell = row.locator("details.channels")
    summary = cell.locator("summary").inner_text()
    assert summary.startswith("81 channels: frequency, acc_0__f_re")  # frequency + 40 re/im pairs
    assert row.evaluate("(r) => r.getBoundingClientRect().height") < 80  # one or two lines, not forty
    cell.locator("summary").click()
    assert "acc_39__f_im" in cell.inner_text()


@contextmanager
def _env(**values):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@pytest.fixture(scope="module")
def idle_server(tmp_path_factory):
    """A server that runs no jobs (DDFS_JOB_WORKERS=0): a job stays queued until the test ends it."""
    with _env(DDFS_JOB_WORKERS="0"):
        url, proc = start_server(tmp_path_factory.mktemp("idle"))
    try:
        yield url
    finally:
        stop_server(proc)


def test_a_job_page_watched_live_keeps_every_fact_after_the_job_ends(browser, idle_server):
    rig = http.post(f"{idle_server}/api/v1/rigs/presets/paper").json()
    ds = _upload(idle_server, "live.csv", _friction_points(), "friction", rig_id=str(rig["id"]))
    job = http.post(f"{idle_server}/api/v1/jobs", json={"kind": "friction_fit", "dataset_ids": [ds["id"]], "params": {"delta": "free"}}).json()
    context = browser.new_context(viewport=VIEWPORT, base_url=idle_server)
    errors: list[str] = []
    try:
        page = context.new_page()
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(f"/jobs/{job['id']}")
        page.wait_for_selector('#job-state[data-status="queued"]', timeout=WAIT_MS)
        # The job ends while the page watches it over the event stream.
        assert http.post(f"{idle_server}/api/v1/jobs/{job['id']}/cancel").status_code == 200
        page.wait_for_selector('#job-state[data-status="cancelled"]', timeout=WAIT_MS)
        # The "end" event comes after the last update, and the page then reads the whole job once
        # more: its finish time is the last fact to arrive (a fixed wait passed before it on a busy host).
        page.wait_for_function("""() => { const dd = [...document.querySelectorAll('#job-facts dt')]
            .find((dt) => dt.textContent === 'Finished')?.nextElementSibling;
            return dd && dd.textContent.endsWith('UTC'); }""", timeout=WAIT_MS)
        facts = page.inner_text("#job-facts")
        assert f"rig {rig['id']} at revision 1" in facts and f"dataset {ds['id']}" in facts
        # "0 parameters" only as a whole number: a kind with 10 parameters prints "10 parameters".
        assert f"{len(job['params'])} parameters" in facts and not re.search(r"(?<!\d)0 parameters", facts)
        assert page.inner_text("#job-kind") == "friction_fit"
    finally:
        context.close()
    assert errors == []


def test_a_missing_job_page_is_a_404(page, server):
    r = http.get(f"{server}/jobs/999999")
    assert r.status_code == 404 and "no job with id 999999" in r.text
