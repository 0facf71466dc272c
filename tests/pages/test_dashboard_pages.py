"""The pages that show before they tell, seen from the server: derived datasets marked and listed
apart, the rig page's tables built on the server, an HTML 404 for an unknown route, a viewer's
pages without write controls, and refusals in the words of how one signed in."""

from __future__ import annotations

import json
import re

import pytest

from ddfs.jobs.runner import execute_job
from tests.api.helpers import sweep_csv, upload
from tests.api.test_access import auth_app, bearer, signed_in  # noqa: F401  (fixtures and helpers of the access tests)
from tests.science.control.rigs import closed_loop_rig
from tests.tolerances import ROUND_OFF_RTOL


def _campaign_data(html: str) -> dict:
    m = re.search(r'<script type="application/json" id="campaign-data">(.*?)</script>', html, re.S)
    assert m
    return json.loads(m.group(1))


def _simulated(client, db, rig_id: int) -> tuple[int, int]:
    r = client.post("/api/v1/jobs", json={"kind": "simulate", "rig_id": rig_id, "params": {"controller": "ccsmc", "duration_s": 0.2}})
    assert r.status_code == 202, r.text
    execute_job(db[1], r.json()["id"], worker_id="test", heartbeat_s=None)
    job = client.get(f"/api/v1/jobs/{r.json()['id']}").json()
    assert job["status"] == "succeeded", job["error"]
    return job["id"], job["output_dataset_ids"][0]


def test_a_simulated_run_is_derived_on_the_campaign_dataset_and_overview_pages(client, db):
    rig = client.post("/api/v1/rigs", json={"name": "sim rig", "parameters": closed_loop_rig().to_dict()}).json()
    job_id, ds_id = _simulated(client, db, rig["id"])
    page = client.get(f"/rigs/{rig['id']}/campaign").text
    # listed apart, with the job that made it, and never offered to a comparison as measured
    derived = page[page.index('id="derived"'):]
    assert f'href="/datasets/{ds_id}"' in derived and f"Made by job {job_id} (simulate)" in derived
    measured = page[page.index('id="measured"'):page.index('id="derived"')]
    assert f"/datasets/{ds_id}" not in measured and "No measured datasets" in measured
    sync = next(c for c in _campaign_data(page)["comparisons"] if c["kind"] == "sync_compare")
    assert ds_id not in sync["dataset_ids"] and not sync["startable"]
    # the dataset's own page and the overview's list say so in the same word
    ds_page = client.get(f"/datasets/{ds_id}").text
    assert 'class="badge derived">derived<' in ds_page and f"Made by job {job_id} (simulate)" in ds_page
    assert f'href="/jobs/{job_id}" title="made by job {job_id}: not a measurement">derived</a>' in client.get("/").text


def test_the_rig_page_tables_are_built_on_the_server(client):
    rig = client.post("/api/v1/rigs/presets/paper").json()
    views = client.get(f"/rigs/{rig['id']}/modes.json", params={"model": "paper", "Z_g": 0, "X_g": 0}).json()
    modes, table3 = views["tables"]
    assert modes["id"] == "modes" and table3["id"] == "table3"
    assert [r["mode"]["text"] for r in modes["rows"]] == ["1", "2", "3", "4", "5"]
    assert all(isinstance(r["frequency_hz"]["text"], str) for r in modes["rows"])  # the page prints the server's text
    two = client.get(f"/rigs/{rig['id']}/modes.json", params={"model": "two_dof"}).json()
    assert [t["id"] for t in two["tables"]] == ["modes"] and len(two["tables"][0]["rows"]) == 2
    k = rig["parameters"]["k_e1"]
    assert client.patch(f"/api/v1/rigs/{rig['id']}", json={"parameters": {"k_e1": 1.1 * k}}).status_code == 200
    diff = client.get(f"/rigs/{rig['id']}/revisions/diff.json", params={"a": 1, "b": 2}).json()
    (row,) = diff["tables"][0]["rows"]
    assert row["name"] == "k_e1" and row["unit"] == "N/m" and row["change"]["text"] == "+10"
    assert row["change"]["value"] == pytest.approx(10.0, rel=ROUND_OFF_RTOL)
    same = client.get(f"/rigs/{rig['id']}/revisions/diff.json", params={"a": 2, "b": 2}).json()
    assert same["tables"] == [] and same["notes"]
    assert client.get(f"/rigs/{rig['id']}/revisions/diff.json", params={"a": 1, "b": 9}).status_code == 404


def test_every_number_of_a_view_table_arrives_as_the_text_to_show(client):
    rig = client.post("/api/v1/rigs/presets/paper").json()
    views = client.get(f"/rigs/{rig['id']}/table3.json").json()
    cells = [v for t in views["tables"] for row in t["rows"] for v in row.values()]
    assert cells and not [v for v in cells if isinstance(v, (int, float))]
    assert any(isinstance(v, dict) and isinstance(v["value"], float) and v["text"] for v in cells)


def test_an_unknown_route_is_an_html_page_for_a_browser_and_a_problem_for_a_script(client):
    page = client.get("/nope", headers={"Accept": "text/html,application/xhtml+xml"})
    assert page.status_code == 404 and page.headers["content-type"].startswith("text/html")
    assert "There is no page at /nope" in page.text and 'href="/"' in page.text
    script = client.get("/nope")
    assert script.status_code == 404 and script.headers["content-type"] == "application/problem+json"
    api = client.get("/api/v1/nope", headers={"Accept": "text/html"})
    assert api.status_code == 404 and api.headers["content-type"] == "application/problem+json"


def test_a_viewer_sees_no_write_control_and_is_told_what_she_lacks(auth_app):  # noqa: F811
    vera, emil = signed_in(auth_app, "vera"), signed_in(auth_app, "emil")
    rig = emil.post("/api/v1/rigs/presets/paper", headers={"X-CSRF-Token": emil.cookies.get("ddfs_csrf")})
    assert rig.status_code == 201, rig.text
    rig_id = rig.json()["id"]
    for c, writer in ((vera, False), (emil, True)):
        overview, jobs, rig_page = c.get("/").text, c.get("/jobs").text, c.get(f"/rigs/{rig_id}").text
        campaign = c.get(f"/rigs/{rig_id}/campaign").text
        assert ('id="new-rig-form"' in overview) is writer and ('class="btn" href="/datasets#upload"' in overview) is writer
        assert bool(re.search(r'id="new-job"[^>]*hidden', jobs)) is not writer
        assert ('id="rename-form"' in rig_page) is writer and ("Save as new revision" in rig_page) is writer
        assert ("Start the comparison" in campaign) is writer
        assert bool(re.search(r'id="upload"[^>]*hidden', c.get("/datasets").text)) is not writer
    # a refusal names the role she lacks, as she signed in (she holds no token)
    r = vera.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig_id}, headers={"X-CSRF-Token": vera.cookies.get("ddfs_csrf")})
    assert r.status_code == 403
    assert r.json()["detail"] == "'vera' is signed in as a viewer; this needs the engineer role (an admin can give it)"
    # a script says what its token lacks
    r = bearer(auth_app, "emil", "read").post("/api/v1/rigs/presets/paper")
    assert r.status_code == 403 and r.json()["detail"] == "this needs a write token; the token acts for 'emil' (an engineer) with the read scope"
    content, _ = sweep_csv(n=50)
    r = upload(bearer(auth_app, "vera", "read"), content)
    assert r.status_code == 403 and "the engineer role and a write token" in r.json()["detail"]
