"""The modal_extract job page in headless Chromium against a real ``ddfs serve``: the candidates
the data did not confirm are listed with their reasons and quality records, and a click on the
stabilisation diagram takes the fully stable pole nearest to it and says which it took.

The data are the weak-beside-strong case of the selection tests (a strong 500 Hz mode, a weak one
on its flank, a third at 700 Hz, four points, 0.5 % noise): its diagram holds fully stable poles
beside poles that are not stable, and a noise column near 307 Hz that the data reject.
"""

from __future__ import annotations

import httpx
import numpy as np
import pytest

from tests.browser.test_dashboard import DRAW_TIMEOUT_MS, JOB_TIMEOUT_MS, shot, upload
from tests.science.identification import identification_cases as cases

pytestmark = pytest.mark.browser

#: The trace meta of the diagram's fully stable poles (pages/figures/modal_extract.py's STABLE_META).
STABLE = "poles: fully stable"
OTHER = "poles: not stable"


def _frf_csv(case) -> str:
    names = [f"p{k}" for k in range(case.H.shape[0])]
    header = ",".join(["frequency"] + [f"{n}_{part}" for n in names for part in ("re", "im")])
    rows = [",".join([f"{f:.6f}"] + [f"{v:.9e}" for h in case.H[:, i] for v in (h.real, h.imag)])
            for i, f in enumerate(case.frequency_hz)]
    return header + "\n" + "\n".join(rows) + "\n"


def _nearest_stable(stable: dict, x: float, y: float, spans: tuple[float, float]) -> int:
    """The test's own reading of 'nearest on the diagram': distance in fractions of each axis' range."""
    d = ((np.asarray(stable["x"]) - x) / spans[0]) ** 2 + ((np.asarray(stable["y"]) - y) / spans[1]) ** 2
    return int(np.argmin(d))


@pytest.fixture(scope="module")
def extract_job(server):
    case = cases.weak_beside_strong_frfs(np.random.default_rng(12))
    ds = upload(server, "weak-beside-strong.csv", _frf_csv(case), "frf")
    r = httpx.post(f"{server}/api/v1/jobs", json={"kind": "modal_extract", "dataset_ids": [ds["id"]], "params": {
        "f_min": case.f_min, "f_max": case.f_max, "frf_kind": case.kind}}, timeout=30)
    assert r.status_code == 202, r.text
    return r.json()["id"]


def test_candidates_are_listed_with_their_reasons_and_quality(page, server, extract_job, screenshots):
    page.goto(f"/jobs/{extract_job}")
    page.wait_for_selector('#job-state[data-status="succeeded"]', timeout=JOB_TIMEOUT_MS)
    job = httpx.get(f"{server}/api/v1/jobs/{extract_job}", timeout=30).json()
    candidates = job["result"]["candidates"]
    assert candidates and all(c["reasons"] for c in candidates)
    table = page.locator('[data-view="table-candidates"]')
    table.wait_for(timeout=DRAW_TIMEOUT_MS)
    text = table.inner_text()
    assert "not modes" in text and "Why not a mode" in text and "Contribution" in text
    for c in candidates:
        assert c["verdict"] in text and c["reasons"][0].split(":")[0] in text
    # the modes' own quality records are one click away
    assert page.locator('[data-view="table-mode_quality"]').count() == 1
    shot(page, screenshots, "modal-extract-candidates")


def test_a_click_snaps_to_the_nearest_fully_stable_pole_and_says_which(page, server, extract_job, screenshots):
    page.goto(f"/jobs/{extract_job}")
    page.wait_for_selector('#job-state[data-status="succeeded"]', timeout=JOB_TIMEOUT_MS)
    page.wait_for_selector("#pole-picking", timeout=DRAW_TIMEOUT_MS)
    views = httpx.get(f"{server}/api/v1/jobs/{extract_job}/figures", timeout=30).json()
    diagram = next(f for f in views["figures"] if f["id"] == "stabilisation")["figure"]["data"]
    stable = next(t for t in diagram if t.get("meta") == STABLE)
    other = next(t for t in diagram if t.get("meta") == OTHER)
    poles = [t for t in diagram if t.get("customdata")]
    xs = [x for t in poles for x in t["x"]]
    ys = [y for t in poles for y in t["y"]]
    spans = (max(xs) - min(xs), max(ys) - min(ys))
    # the pole that is not stable lying nearest in frequency to a fully stable one: the click a
    # hand meant for the stable pole and Plotly gave to its neighbour
    k = min(range(len(other["x"])), key=lambda i: min(abs(other["x"][i] - x) for x in stable["x"]))
    x, y, zeta = other["x"][k], other["y"][k], other["customdata"][k]
    want = _nearest_stable(stable, x, y, spans)
    page.evaluate("""([x, y, zeta]) => { const gd = document.querySelector('[data-view="figure-stabilisation"]');
        gd.emit('plotly_click', { points: [{ x, y, customdata: zeta }] }); }""", [x, y, zeta])
    page.wait_for_selector("#picked-poles li", timeout=DRAW_TIMEOUT_MS)
    status = page.inner_text("#pick-status")
    took = f"{stable['x'][want]:.2f} Hz"
    assert f"Took the fully stable pole at {took}" in status and f"order {stable['y'][want]})" in status
    assert f"the nearest to the click at {x:.2f} Hz (order {y}), a pole that is not stable" in status
    assert page.inner_text("#picked-poles").startswith(took)
    shot(page, screenshots, "modal-extract-snapped")
    # a click on the very pole it took drops it again
    page.evaluate("""([x, y, zeta]) => { const gd = document.querySelector('[data-view="figure-stabilisation"]');
        gd.emit('plotly_click', { points: [{ x, y, customdata: zeta }] }); }""",
                  [stable["x"][want], stable["y"][want], stable["customdata"][want]])
    page.wait_for_function("() => document.querySelectorAll('#picked-poles li').length === 0", timeout=DRAW_TIMEOUT_MS)
    assert page.inner_text("#pick-status").startswith(f"Dropped the fully stable pole at {took}")
    assert page.locator("#run-picked").is_disabled()
