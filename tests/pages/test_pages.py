"""Every page renders (200, the right <title>) on a migrated database, and the page assets are
served by the app itself (Plotly.js from the installed plotly package, never a CDN)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import plotly
import pytest

from ddfs.pages import PLOTLY_URL, plotly_bundle_path
from ddfs.pages.figures import DISPLAY_AMPLITUDE, mode_shape_figure, mode_shape_geometry
from ddfs.pages.theme import COLOURS, css_variables
from ddfs.science.dynamics import modes
from ddfs.science.presets import paper_preset
from tests.api.helpers import sweep_csv, upload
from tests.tolerances import ROUND_OFF_RTOL, PAGES_GEOMETRY_ABS

FRONTEND = Path(__file__).resolve().parents[2] / "frontend"


def title(html: str) -> str:
    m = re.search(r"<title>(.*?)</title>", html, re.S)
    assert m, "page has no <title>"
    return m.group(1).strip()


@pytest.fixture
def rig(client):
    r = client.post("/api/v1/rigs/presets/paper")
    assert r.status_code == 201, r.text
    return r.json()


@pytest.fixture
def dataset(client):
    content, _ = sweep_csv()
    r = upload(client, content, filename="page-run.csv", tags="a,b", meta='{"Z_g": 0.15}')
    assert r.status_code == 201, r.text
    return r.json()


def test_overview_empty_says_how_to_start(client):
    r = client.get("/")
    assert r.status_code == 200
    assert title(r.text) == "Overview · DDFS Lab"
    assert "No datasets yet" in r.text and "ddfs import" in r.text and "/datasets#upload" in r.text
    assert "No rigs yet" in r.text


def test_overview_lists_rigs_and_recent_datasets(client, rig, dataset):
    r = client.get("/")
    assert r.status_code == 200
    assert f'href="/rigs/{rig["id"]}"' in r.text and f'href="/datasets/{dataset["id"]}"' in r.text
    assert "Z_g (m)" in r.text  # units in column headers


def test_rig_page(client, rig):
    r = client.get(f"/rigs/{rig['id']}")
    assert r.status_code == 200
    assert title(r.text) == f"Rig {rig['name']} · DDFS Lab"
    # every flat parameter has an input with its current value and its unit next to it
    for name, unit in (("m_s", "kg"), ("k_e1", "N/m"), ("L", "m")):
        m = re.search(rf'id="p-{name}"[^>]*value="([^"]*)"', r.text)
        assert m and float(m.group(1)) == pytest.approx(rig["parameters"][name], rel=ROUND_OFF_RTOL)
        assert re.search(rf'id="p-{name}".*?<span class="unit">{re.escape(unit)}</span>', r.text, re.S)
    assert PLOTLY_URL in r.text and "cdn" not in r.text.lower()


def test_missing_rig_dataset_and_job_are_html_404s(client):
    for url in ("/rigs/999999", "/datasets/999999", "/jobs/999999"):
        r = client.get(url)
        assert r.status_code == 404 and r.headers["content-type"].startswith("text/html")
        assert title(r.text) == "Not found · DDFS Lab"


def test_datasets_page(client, rig):
    r = client.get("/datasets")
    assert r.status_code == 200
    assert title(r.text) == "Datasets · DDFS Lab"
    assert 'id="dropzone"' in r.text and 'type="file"' in r.text
    assert f'<option value="{rig["id"]}">{rig["name"]}</option>' in r.text
    assert '<option value="friction"' in r.text


def test_dataset_page(client, dataset):
    r = client.get(f"/datasets/{dataset['id']}")
    assert r.status_code == 200
    assert title(r.text) == "Dataset page-run.csv · DDFS Lab"
    assert f"/api/v1/datasets/{dataset['id']}/file" in r.text and f"/api/v1/datasets/{dataset['id']}/csv" in r.text
    for c in dataset["channels"]:
        assert f'<td class="mono">{c["name"]}</td><td>{c["unit"] or "–"}</td>' in r.text
    assert 'value="0.15"' in r.text  # Z_g editable


def test_jobs_pages(client):
    r = client.get("/jobs")
    assert r.status_code == 200 and title(r.text) == "Jobs · DDFS Lab"
    rig = client.post("/api/v1/rigs/presets/paper").json()
    job = client.post("/api/v1/jobs", json={"kind": "modal_analysis", "rig_id": rig["id"]}).json()
    r = client.get(f"/jobs/{job['id']}")
    assert r.status_code == 200 and title(r.text) == f"Job {job['id']} · DDFS Lab"


def test_static_modules_and_plotly_are_served_locally(client):
    r = client.get(PLOTLY_URL)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/javascript")
    assert r.content == plotly_bundle_path().read_bytes()
    for js in sorted((FRONTEND / "static" / "js").rglob("*.js")):
        rel = js.relative_to(FRONTEND / "static").as_posix()
        r = client.get(f"/static/{rel}")
        assert r.status_code == 200, rel
        # no page code loads anything from outside the app (the lab network has no internet)
        assert not re.search(r"https?://", r.text), f"{rel} refers to an external URL"
    for template in (FRONTEND / "templates").glob("*.html"):
        assert not re.search(r"""(src|href)=["']https?://""", template.read_text()), template.name


def test_colours_are_defined_once_and_reach_the_pages(client):
    # The pages link the colours as a stylesheet (the CSP forbids an inline <style>).
    assert 'href="/theme.css"' in client.get("/").text
    r = client.get("/theme.css")
    assert r.headers["content-type"].startswith("text/css") and css_variables() in r.text
    for meaning in ("measured", "model", "model2"):
        assert f"--c-{meaning}: {COLOURS[meaning]};" in r.text
    css = (FRONTEND / "static" / "css" / "app.css").read_text()
    js = "\n".join(p.read_text() for p in (FRONTEND / "static" / "js").rglob("*.js"))
    for value in COLOURS.values():
        assert value not in css and value not in js, f"colour {value} is repeated outside pages/theme.py"


def test_mode_shape_json(client, rig):
    r = client.get(f"/rigs/{rig['id']}/mode-shape.json", params={"mode": 2})
    assert r.status_code == 200
    fig = r.json()
    assert fig["layout"]["meta"]["index"] == 2 and len(fig["frames"]) >= 4
    assert len(fig["layout"]["sliders"][0]["steps"]) == len(fig["frames"])
    bad = client.get(f"/rigs/{rig['id']}/mode-shape.json", params={"mode": 9})
    assert bad.status_code == 422 and "mode_index" in bad.json()["detail"]
    assert client.get("/rigs/999999/mode-shape.json").status_code == 404


def test_mode_shape_geometry_is_the_rigid_stage_kinematics():
    """Corners follow eq. 8-9: for the pure pitch mode of the paper rig (theta_gx only), the
    corners move in z by y_p * theta_gx and not at all in y (they lie in the screw plane)."""
    params = paper_preset()
    res = modes(params)
    pitch = next(m for m in res.modes if m.name == "pitch")
    g = mode_shape_geometry(params, pitch.shape)
    theta = pitch.shape["theta_gx"]
    np.testing.assert_allclose(g.stage_shape[:, 2], g.stage[:, 1] * theta, atol=PAGES_GEOMETRY_ABS)
    # nuts carry the nut DOFs y1, y2 of the 5-DOF model
    np.testing.assert_allclose(g.nut_shape[:, 1], [pitch.shape["y1"], pitch.shape["y2"]], atol=PAGES_GEOMETRY_ABS)


def test_mode_shape_figure_scales_to_the_display_amplitude():
    params = paper_preset()
    fig = mode_shape_figure(params, mode_index=1, frames=8)
    stage0 = np.array([fig["data"][1][k] for k in "xyz"], dtype=float)  # undeformed outline
    largest = 0.0
    for frame in fig["frames"]:
        moved = np.array([frame["data"][0][k] for k in "xyz"], dtype=float)
        largest = max(largest, float(np.abs(moved - stage0).max()))
    assert largest <= DISPLAY_AMPLITUDE * params.L * (1 + 1e-12)
    assert largest > 0.5 * DISPLAY_AMPLITUDE * params.L
    with pytest.raises(ValueError, match="frames"):
        mode_shape_figure(params, mode_index=1, frames=2)


def test_plotly_bundle_is_the_installed_package():
    assert plotly_bundle_path().parent.parent == Path(plotly.__file__).resolve().parent


def test_the_basic_plotly_bundle_matches_the_full_one(client):
    from ddfs.pages import PLOTLY_BASIC, plotly_bundle_path, plotly_js_version

    assert plotly_js_version(PLOTLY_BASIC) == plotly_js_version(plotly_bundle_path())
    page = client.get("/datasets")
    assert page.status_code == 200


def test_accepted_formats_are_listed_from_the_format_registry(client):
    from ddfs.ingest import ACCEPTED, FORMATS

    assert all(f.title in ACCEPTED for f in FORMATS) and ACCEPTED.count("MATLAB") == 1
    assert ACCEPTED in client.get("/datasets").text
    spec = client.get("/openapi.json").json()["paths"]["/api/v1/datasets"]["post"]["requestBody"]["content"]
    assert ACCEPTED in spec["multipart/form-data"]["schema"]["properties"]["file"]["description"]
