"""Dataset plots an engineer can read: the whole record to its last sample, synchronous errors in
um instead of four near-identical positions, pitch error against position as well as time."""

from __future__ import annotations

import httpx
import numpy as np
import pytest

pytestmark = pytest.mark.browser

WAIT_MS = 20_000
TRACE = "#plot.js-plotly-plot .scatterlayer .trace"
http = httpx.Client(timeout=60)


def _csv(cols: dict[str, np.ndarray]) -> bytes:
    rows = "\n".join(",".join(repr(float(v)) for v in row) for row in zip(*cols.values()))
    return (",".join(cols) + "\n" + rows + "\n").encode()


def _upload(server, name, content, kind, meta="{}") -> dict:
    r = http.post(f"{server}/api/v1/datasets", data={"kind": kind, "meta": meta}, files={"file": (name, content, "text/csv")})
    assert r.status_code == 201, r.text
    return r.json()


def test_a_long_record_is_drawn_to_its_last_sample(page, server):
    n, fs = 34_401, 20_000.0  # 1.72 s: n does not divide into the plot's buckets
    t = np.arange(n) / fs
    ds = _upload(server, "long-tail.csv", _csv({"time": t, "u1": np.sin(2 * np.pi * 30 * t), "y1": np.cos(2 * np.pi * 7 * t)}), "sweep_sine",
                 '{"inputs": ["u1"], "outputs": ["y1"]}')
    page.goto(f"/datasets/{ds['id']}")
    page.wait_for_selector(TRACE, timeout=WAIT_MS)
    page.wait_for_function("() => document.getElementById('plot-status').textContent.includes('decimated')", timeout=WAIT_MS)
    last = page.evaluate("() => document.getElementById('plot').data.map((tr) => tr.x[tr.x.length - 1])")
    assert last == [pytest.approx(t[-1], abs=1e-12)] * 2


def test_a_sync_error_run_draws_the_errors_in_micrometres(page, server):
    n = 4000
    t = np.arange(n) / 2000.0
    ref = 0.02 * t
    y1, y2 = ref + 1e-6 * np.sin(9 * t), ref - 4e-6 * np.sin(9 * t)
    ds = _upload(server, "sync-run.csv", _csv({"time": t, "y1_ref": ref, "y1": y1, "y2_ref": ref, "y2": y2}), "sync_error", '{"X_g": 0.2}')
    page.goto(f"/datasets/{ds['id']}")
    page.wait_for_selector(TRACE, timeout=WAIT_MS)
    titles = page.locator("#plot .g-ytitle, #plot .g-y2title, #plot .g-y3title").all_text_contents()
    assert titles == ["sync_error (µm)", "tracking_error_y1 (µm)", "tracking_error_y2 (µm)"]
    drawn = page.evaluate("() => document.getElementById('plot').data[0].y")
    expected = (y2 - y1) * 1e6
    assert max(drawn) == pytest.approx(expected.max(), rel=1e-9) and min(drawn) == pytest.approx(expected.min(), rel=1e-9)
    assert "y2 - y1" in page.inner_text("#plot-hint")


def test_a_pitch_error_run_draws_theta_against_position_too(page, server):
    n = 3000
    t = np.arange(n) / 1000.0
    position = 0.1 * t
    theta = 5e-6 * np.sin(2 * np.pi * position / 0.1)
    ds = _upload(server, "pitch-run.csv", _csv({"time": t, "position": position, "theta_gx": theta}), "pitch_error", '{"Z_g": 0.15, "X_g": 0.0}')
    page.goto(f"/datasets/{ds['id']}")
    page.wait_for_selector(TRACE, timeout=WAIT_MS)
    page.wait_for_selector("#plot-position.js-plotly-plot .scatterlayer .trace", timeout=WAIT_MS)
    assert page.locator("#plot-position .g-xtitle").text_content() == "position (m)"
    assert page.locator("#plot-position .g-ytitle").text_content() == "theta_gx (µrad)"
    assert "theta_gx (µrad)" in page.locator("#plot .g-ytitle").all_text_contents()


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
    n_lines = 1281  # the FRF: it used to be cut to the first 1216 lines
    ds = _upload(server, "mimo-frf.csv", _mimo_frf_csv(n_lines, outputs=12, inputs=2), "frf", '{"quantity": "accelerance"}')
    page.goto(f"/datasets/{ds['id']}")
    page.wait_for_selector(TRACE, timeout=WAIT_MS)
    grid = page.locator("#frf-grid")
    assert grid.locator("thead th").all_inner_texts()[1:] == ["force_0", "force_1"]
    assert grid.locator("tbody tr").count() == 12
    magnitudes = page.evaluate("() => document.getElementById('plot').data.filter((t) => !t.yaxis || t.yaxis === 'y')")
    assert len(magnitudes) == 8 and all(len(t["x"]) == n_lines for t in magnitudes)  # every line, no truncation
    styles = {(t["line"]["color"], t["line"]["dash"]) for t in magnitudes}
    assert len(styles) == len(magnitudes)  # no two traces look alike
    assert "every one of 1281 frequency lines" in page.inner_text("#plot-status")
    assert page.locator("#plot .g-ytitle").first.text_content() == "accelerance |H| (dB)"  # no units row in this file
    # The legend sits right of the plotting area, not over the magnitude panel.
    assert page.evaluate("""() => { const gd = document.getElementById('plot'), s = gd._fullLayout._size;
        return gd.querySelector('.legend').getBoundingClientRect().left - gd.getBoundingClientRect().left >= s.l + s.w - 1; }""")
    # Pick the second excitation of one response: a dashed trace appears.
    grid.locator('input[data-pair="acc_3__force_1"]').check()
    page.wait_for_function("() => document.getElementById('plot').data.some((t) => t.name === 'acc_3 / force_1')", timeout=WAIT_MS)
    dashed = page.evaluate("() => document.getElementById('plot').data.find((t) => t.name === 'acc_3 / force_1').line.dash")
    assert dashed == "dash"
    assert page.evaluate("() => document.getElementById('plot').layout.xaxis.type") == "log"
    page.click("#frf-scale")
    page.wait_for_function("() => document.getElementById('plot').layout.xaxis.type === 'linear'", timeout=WAIT_MS)
    coherence = page.evaluate("() => document.getElementById('plot').layout.yaxis2.title.text")
    assert coherence == "coherence (–)"


def test_frf_quantities_never_share_an_axis(page, server):
    f = np.linspace(1.0, 100.0, 200)
    cols = {"frequency": f, "disp__force_re": 1e-6 / f, "disp__force_im": 0 * f, "acc__force_re": f, "acc__force_im": 0 * f}
    lines = _csv(cols).decode().split("\n")
    # Each pair in its own unit, named in the header ("name [unit]").
    lines[0] = "frequency [Hz],disp__force_re [m/N],disp__force_im [m/N],acc__force_re [m/s^2/N],acc__force_im [m/s^2/N]"
    ds = _upload(server, "two-quantities.csv", "\n".join(lines).encode(), "frf")
    page.goto(f"/datasets/{ds['id']}")
    page.wait_for_selector(TRACE, timeout=WAIT_MS)
    names = page.evaluate("() => document.getElementById('plot').data.filter((t) => t.showlegend !== false).map((t) => t.name)")
    assert names == ["disp / force"]
    assert page.locator("#plot .g-ytitle").first.text_content() == "|H| (dB re 1 m/N)"
    page.select_option("#frf-quantity", "m/s^2/N")
    page.wait_for_function("() => document.getElementById('plot').data.some((t) => t.name === 'acc / force')", timeout=WAIT_MS)
    names = page.evaluate("() => document.getElementById('plot').data.filter((t) => t.showlegend !== false).map((t) => t.name)")
    assert names == ["acc / force"]
