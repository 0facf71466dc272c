"""Dataset plots an engineer can read, built on the server by each kind's declared views and
drawn by the one renderer: every kind's page draws traces with the expected names and units;
the whole record to its last sample; zooms refetch decimated data for the visible range;
synchronous errors in um instead of four near-identical positions; pitch error against
position as well as time; the FRF viewer's picker, legend and every frequency line."""

from __future__ import annotations

import httpx
import numpy as np
import pytest

from ddfs.ingest import KINDS
from tests.tolerances import ROUND_OFF_RTOL

pytestmark = pytest.mark.browser

WAIT_MS = 20_000
http = httpx.Client(timeout=60)


def fig(view: str) -> str:
    return f'#dataset-views [data-view="figure-{view}"]'


def traces_of(page, view: str) -> list[dict]:
    """The drawn traces of one figure, their typed arrays (decoded by Plotly into ``_fullData``) as lists."""
    page.wait_for_selector(f"{fig(view)}.js-plotly-plot .scatterlayer .trace", state="attached", timeout=WAIT_MS)
    return page.evaluate("""(sel) => document.querySelector(sel)._fullData.map((t) => ({name: t.name, yaxis: t.yaxis || 'y',
        showlegend: t.showlegend, line: t.line, x: Array.from(t.x), y: Array.from(t.y)}))""", fig(view))


def titles(page, view: str, axis: str) -> list[str]:
    return page.locator(f"{fig(view)} .{axis}title").all_text_contents()


def _csv(cols: dict[str, np.ndarray]) -> bytes:
    rows = "\n".join(",".join(repr(float(v)) for v in row) for row in zip(*cols.values()))
    return (",".join(cols) + "\n" + rows + "\n").encode()


def _upload(server, name, content, kind, meta="{}") -> dict:
    r = http.post(f"{server}/api/v1/datasets", data={"kind": kind, "meta": meta}, files={"file": (name, content, "text/csv")})
    assert r.status_code == 201, r.text
    return r.json()


def _time(n: int, fs: float) -> np.ndarray:
    return np.arange(n) / fs


# One small record per kind: (columns, meta, figure id, expected trace names, expected x title, expected y titles).
def _kind_cases():
    t = _time(600, 1000.0)
    s = np.sin(2 * np.pi * 5 * t)
    f = np.linspace(1, 200, 300)
    h = 1 / (1e4 - (2 * np.pi * f) ** 2 + 20j * f)
    axis = np.where(np.arange(40) < 20, 1.0, 2.0)
    v = np.tile(np.linspace(-0.2, 0.2, 20), 2)
    return {
        "friction": ({"axis": axis, "velocity": v, "force": 30 * np.sign(v) + 100 * v}, "{}", "friction",
                     ["measured, axis y1", "measured, axis y2"], "velocity (m/s)", ["force (N)"]),
        "sweep_sine": ({"time": t, "u1": s, "y1": 1e-5 * s}, '{"inputs": ["u1"], "outputs": ["y1"]}', "time",
                       ["u1", "y1"], "time (s)", ["u1 (–)", "y1 (–)"]),
        "hammer": ({"time": t, "force": np.exp(-((t - 0.1) / 0.002) ** 2), "a1": s}, "{}", "time",
                   ["force", "a1"], "time (s)", ["force (N)", "a1 (–)"]),
        "accel_run": ({"time": t, "axis": np.ones_like(t), "acceleration": s, "velocity": s / 31, "force": 10 * s}, "{}", "time",
                      ["axis", "acceleration", "velocity", "force"], "time (s)", ["axis (–)", "acceleration (m/s^2)", "velocity (m/s)", "force (N)"]),
        "frf": ({"frequency": f, "disp__force_re": h.real, "disp__force_im": h.imag}, "{}", "frf-1",
                ["disp / force", "∠disp__force"], "frequency (Hz)", ["|H| (dB)", "phase (deg)"]),
        "modal_table": ({"mode": np.array([1.0, 2.0, 3.0]), "frequency": np.array([41.0, 95.0, 160.0])}, "{}", "modes",
                        ["measured"], "mode (–)", ["natural frequency (Hz)"]),
        "pitch_error": ({"time": t, "position": 0.1 * t, "theta_gx": 3e-6 * s}, '{"Z_g": 0.15}', "time",
                        ["theta_gx", "position"], "time (s)", ["theta_gx (µrad)", "position (m)"]),
        "sync_error": ({"time": t, "y1_ref": 0.02 * t, "y1": 0.02 * t + 1e-6 * s, "y2_ref": 0.02 * t, "y2": 0.02 * t - 2e-6 * s},
                       '{"X_g": 0.2}', "time", ["sync_error", "tracking_error_y1", "tracking_error_y2"], "time (s)",
                       ["sync_error (µm)", "tracking_error_y1 (µm)", "tracking_error_y2 (µm)"]),
    }


def test_every_kind_has_a_case_here():
    assert set(_kind_cases()) == set(KINDS)


@pytest.mark.parametrize("kind", sorted(_kind_cases()))
def test_each_kind_draws_its_traces_with_names_and_units(page, server, kind):
    cols, meta, view, names, x_title, y_titles = _kind_cases()[kind]
    ds = _upload(server, f"{kind}.csv", _csv(cols), kind, meta)
    page.goto(f"/datasets/{ds['id']}")
    drawn = traces_of(page, view)
    assert [t["name"] for t in drawn] == names
    assert titles(page, view, "g-x") == [x_title]
    assert page.locator(f"{fig(view)} [class^='g-y'][class$='title']").all_text_contents() == y_titles
    assert all(len(t["x"]) == len(t["y"]) > 0 for t in drawn), [(t["name"], len(t["x"]), len(t["y"])) for t in drawn]


def test_a_long_record_is_drawn_to_its_last_sample_and_a_zoom_refetches_the_range(page, server):
    n, fs = 34_401, 20_000.0  # 1.72 s: n does not divide into the plot's buckets (nor the overview's)
    t = _time(n, fs)
    ds = _upload(server, "long-tail.csv", _csv({"time": t, "u1": np.sin(2 * np.pi * 30 * t), "y1": np.cos(2 * np.pi * 7 * t)}), "sweep_sine",
                 '{"inputs": ["u1"], "outputs": ["y1"]}')
    page.goto(f"/datasets/{ds['id']}")
    drawn = traces_of(page, "time")
    assert [tr["x"][-1] for tr in drawn] == [pytest.approx(t[-1], rel=ROUND_OFF_RTOL, abs=0)] * 2
    assert all(len(tr["x"]) <= 1400 for tr in drawn)
    assert "min/max-decimated" in page.inner_text(f"{fig('time')} + p")
    with page.expect_response(lambda r: "/figures?" in r.url and "x_min=" in r.url) as got:
        page.evaluate("(s) => Plotly.relayout(document.querySelector(s), {'xaxis.range': [0.5, 0.52]})", fig("time"))
    assert got.value.status == 200
    page.wait_for_function("(s) => document.querySelector(s + ' + p').textContent.includes('in view') && "
                           "!document.querySelector(s + ' + p').textContent.includes('loading')", arg=fig("time"), timeout=WAIT_MS)
    zoomed = traces_of(page, "time")
    xs = np.array(zoomed[0]["x"])
    assert xs.min() <= 0.5 and xs.max() >= 0.52 and xs.max() - xs.min() < 0.03  # the visible range, one sample beyond each edge
    assert np.allclose(np.diff(xs), 1 / fs)  # 401 samples fit: every one is drawn
    # the picker: unchecking a channel redraws without it
    with page.expect_response(lambda r: "/figures?" in r.url):
        page.locator(f'[data-picker="time"] input[value="u1"]').uncheck()
    page.wait_for_function("(s) => document.querySelector(s).data.length === 1", arg=fig("time"), timeout=WAIT_MS)
    assert [tr["name"] for tr in traces_of(page, "time")] == ["y1"]


def test_a_sync_error_run_draws_the_errors_in_micrometres(page, server):
    n = 4000
    t = _time(n, 2000.0)
    ref = 0.02 * t
    y1, y2 = ref + 1e-6 * np.sin(9 * t), ref - 4e-6 * np.sin(9 * t)
    ds = _upload(server, "sync-run.csv", _csv({"time": t, "y1_ref": ref, "y1": y1, "y2_ref": ref, "y2": y2}), "sync_error", '{"X_g": 0.2}')
    page.goto(f"/datasets/{ds['id']}")
    drawn = traces_of(page, "time")
    expected = {"sync_error": (y2 - y1) * 1e6, "tracking_error_y1": (y1 - ref) * 1e6, "tracking_error_y2": (y2 - ref) * 1e6}
    assert [tr["name"] for tr in drawn] == list(expected)
    # the envelope of each derived error, exactly, in um: a difference of positions 1e4 times larger,
    # to the rounding of those positions (a few ulp of the largest, in um)
    cancel = 4 * np.finfo(float).eps * 1e6 * np.abs(np.concatenate([y1, y2, ref])).max()
    for tr in drawn:
        assert max(tr["y"]) == pytest.approx(expected[tr["name"]].max(), rel=0, abs=cancel)
        assert min(tr["y"]) == pytest.approx(expected[tr["name"]].min(), rel=0, abs=cancel)
    assert "y2 - y1" in page.inner_text(f"{fig('time')} + p")
    # the stored positions stay one click away
    assert page.locator('[data-picker="time"] input').evaluate_all("(els) => els.map((e) => e.value)") == [
        "sync_error", "tracking_error_y1", "tracking_error_y2", "y1_ref", "y1", "y2_ref", "y2"]


def test_a_pitch_error_run_draws_theta_against_position_too(page, server):
    n = 3000
    t = _time(n, 1000.0)
    position = 0.1 * t
    theta = 5e-6 * np.sin(2 * np.pi * position / 0.1)
    ds = _upload(server, "pitch-run.csv", _csv({"time": t, "position": position, "theta_gx": theta}), "pitch_error", '{"Z_g": 0.15, "X_g": 0.0}')
    page.goto(f"/datasets/{ds['id']}")
    assert "theta_gx (µrad)" in page.locator(f"{fig('time')} .g-ytitle").all_text_contents()
    scatter = traces_of(page, "position")
    assert titles(page, "position", "g-x") == ["position (m)"] and titles(page, "position", "g-y") == ["theta_gx (µrad)"]
    x, y = np.array(scatter[0]["x"]), np.array(scatter[0]["y"])
    # true (position, theta) pairs: theta in urad (5 urad amplitude) from the same stored position
    np.testing.assert_allclose(y, 5 * np.sin(2 * np.pi * x / 0.1), rtol=0, atol=ROUND_OFF_RTOL * 5)


def _mimo_frf_csv(n_lines: int, outputs: int, inputs: int) -> bytes:
    f = np.linspace(1.0, 500.0, n_lines)
    cols = {"frequency": f}
    for o in range(outputs):
        for i in range(inputs):
            wn = 2 * np.pi * (40 + 30 * o + 5 * i)
            w = 2 * np.pi * f
            h = -(w**2) / (wn**2 - w**2 + 2j * 0.02 * wn * w)
            cols[f"acc_{o}__force_{i}_re"], cols[f"acc_{o}__force_{i}_im"] = h.real, h.imag
        cols[f"acc_{o}__coh"] = np.full(n_lines, 0.95)
    return _csv(cols)


def test_the_frf_viewer_picks_traces_keeps_the_legend_outside_and_every_line(page, server):
    n_lines = 1281  # the issue's FRF: it used to be cut to the first 1216 lines
    ds = _upload(server, "mimo-frf.csv", _mimo_frf_csv(n_lines, outputs=12, inputs=2), "frf", '{"quantity": "accelerance"}')
    page.goto(f"/datasets/{ds['id']}")
    drawn = traces_of(page, "frf-1")
    grid = page.locator('[data-picker="frf-1"]')
    assert grid.locator("thead th").all_inner_texts()[1:] == ["force_0", "force_1"]
    assert grid.locator("tbody tr").count() == 12
    magnitudes = [t for t in drawn if t["yaxis"] == "y"]
    assert len(magnitudes) == 8 and all(len(t["x"]) == n_lines for t in magnitudes)  # every line, no truncation
    assert len({(t["line"]["color"], t["line"]["dash"]) for t in magnitudes}) == len(magnitudes)  # no two traces look alike
    assert "every one of 1,281 frequency lines" in page.inner_text(f"{fig('frf-1')} + p")
    assert page.locator(f"{fig('frf-1')} .g-ytitle").first.text_content() == "accelerance |H| (dB)"  # no units row in this file
    # the magnitude is the server's 20 log10 |H| of the stored pair
    f = np.linspace(1.0, 500.0, n_lines)
    w, wn = 2 * np.pi * f, 2 * np.pi * 40
    expected_db = 20 * np.log10(np.abs(-(w**2) / (wn**2 - w**2 + 2j * 0.02 * wn * w)))
    np.testing.assert_allclose(magnitudes[0]["y"], expected_db, rtol=0, atol=ROUND_OFF_RTOL * np.abs(expected_db).max())
    # The legend sits right of the plotting area, not over the magnitude panel.
    assert page.evaluate("""(s) => { const gd = document.querySelector(s), z = gd._fullLayout._size;
        return gd.querySelector('.legend').getBoundingClientRect().left - gd.getBoundingClientRect().left >= z.l + z.w - 1; }""", fig("frf-1"))
    # Pick the second excitation of one response: a dashed trace appears.
    grid.locator('input[data-pair="acc_3__force_1"]').check()
    page.wait_for_function("(s) => document.querySelector(s).data.some((t) => t.name === 'acc_3 / force_1')", arg=fig("frf-1"), timeout=WAIT_MS)
    assert page.evaluate("(s) => document.querySelector(s).data.find((t) => t.name === 'acc_3 / force_1').line.dash", fig("frf-1")) == "dash"
    assert page.evaluate("(s) => document.querySelector(s).layout.xaxis.type", fig("frf-1")) == "log"
    page.click('[data-scale="frf-1"]')
    page.wait_for_function("(s) => document.querySelector(s).layout.xaxis.type === 'linear'", arg=fig("frf-1"), timeout=WAIT_MS)
    assert page.evaluate("(s) => document.querySelector(s).layout.yaxis2.title.text", fig("frf-1")) == "coherence (–)"


def test_frf_quantities_never_share_an_axis(page, server):
    f = np.linspace(1.0, 100.0, 200)
    cols = {"frequency": f, "disp__force_re": 1e-6 / f, "disp__force_im": 0 * f, "acc__force_re": f, "acc__force_im": 0 * f}
    lines = _csv(cols).decode().split("\n")
    # Each pair in its own unit, named in the header ("name [unit]").
    lines[0] = "frequency [Hz],disp__force_re [m/N],disp__force_im [m/N],acc__force_re [m/s^2/N],acc__force_im [m/s^2/N]"
    ds = _upload(server, "two-quantities.csv", "\n".join(lines).encode(), "frf")
    page.goto(f"/datasets/{ds['id']}")
    for view, name, title in (("frf-1", "disp / force", "|H| (dB re 1 m/N)"), ("frf-2", "acc / force", "|H| (dB re 1 m/s^2/N)")):
        assert [t["name"] for t in traces_of(page, view) if t["showlegend"] is not False] == [name]
        assert page.locator(f"{fig(view)} .g-ytitle").first.text_content() == title
