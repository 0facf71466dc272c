"""Dataset-page benchmark (issue 7): in headless Chromium, the page of a 2.4 M-sample, 8-channel
record draws its first plot within 1.5 s of navigation, and no JSON response of the page exceeds
1 MB; issue 13: at most 1.3 times the cost of a short record's page, and the short page faster.

Baseline in the same run: the page of a 4,000-sample record with the same channels (the cost of
the page itself, Plotly.js included); the ratio says what the record length adds.

The rig page and a rig's campaign page (issue 27) are timed in the same run against the same
baseline: cold first plot of each, goal <= 1.5 s and <= 1.3 x the baseline. The campaign is
bench_campaign.py's (18 hammer records at 9 configurations, 9 pitch and 3 synchronous-error
runs, the four comparison jobs run by the real runner); the rig page is that campaign's rig
(its sweeps draw the measured modes too).

The records are written straight into a fresh SQLite store through the storage repository (a
2.4 M-row upload would time the CSV parser, which bench_upload.py measures), then a real
``ddfs serve`` serves them. "First plot" is the ``ddfs:first-plot`` performance mark the page
sets after Plotly has drawn, relative to navigation start; a coarse zoom (served from the stored
overviews) and a fine one (from the raw samples) are timed too, and a profile of the cold visit
(server time of the HTML, requests, Plotly.js load) says where the short page's time goes.

    python bench/bench_pages.py [--samples 2400000] [--repeat 3] [--no-rig-pages]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests.browser.conftest import CHROMIUM_ARGS, VIEWPORT, start_server, stop_server  # noqa: E402

FS = 10_000.0
N_CHANNELS = 8
GOAL_FIRST_PLOT_S = 1.5
GOAL_JSON_BYTES = 1_000_000
GOAL_RATIO = 1.3
BASELINE_SAMPLES = 4_000
PLOT = '#dataset-views [data-view="figure-time"]'


def store_record(data_dir: Path, n: int, name: str, seed: int) -> int:
    """A sweep-sine record (time + 8 channels, SI) stored directly; returns its dataset id."""
    from ddfs.science.measurement import Measurement
    from ddfs.storage import datasets as repo
    from ddfs.storage.database import make_engine, make_session_factory, session_scope
    from ddfs.storage.migrate import upgrade

    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    phase = 2 * np.pi * (1 * t + 0.5 * 99 * t**2 / (n / FS))
    arrays = {"time": t, "u1": np.sin(phase), "u2": rng.normal(0, 0.3, n)}
    units = {"time": "s", "u1": "V", "u2": "V"}
    for j in range(1, N_CHANNELS - 1):
        arrays[f"y{j}"] = 1e-5 * np.sin(phase - j) + rng.normal(0, 1e-7, n)
        units[f"y{j}"] = "m"
    m = Measurement.from_arrays(arrays, units=units, sample_rate=FS)
    engine = make_engine(f"sqlite:///{data_dir / 'ddfs.db'}")
    upgrade(engine)
    with session_scope(make_session_factory(engine)) as session:
        ds = repo.create(session, kind="sweep_sine", name=name, fmt="bench", original_filename=f"{name}.txt",
                         original=f"bench_pages.py synthesised record, {n} samples, seed {seed}".encode(), original_sha256=None,
                         measurement=m, meta={"inputs": ["u1"], "outputs": [f"y{j}" for j in range(1, N_CHANNELS - 1)]})
        ds_id = ds.id
    engine.dispose()
    return ds_id


def measure(browser, base: str, ds_id: int, n: int) -> dict:
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    sizes: list[tuple[str, int]] = []
    errors: list[str] = []

    def on_response(r):
        if any(t in (r.headers.get("content-type") or "") for t in ("json", "html")):  # the page embeds its first figures
            sizes.append((r.url.split("?")[0].replace(base, ""), len(r.body())))

    page.on("response", on_response)
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    def first_plot_after_navigation() -> float:
        page.goto(f"{base}/datasets/{ds_id}")
        page.wait_for_function("() => performance.getEntriesByName('ddfs:first-plot').length > 0", timeout=60_000)
        return page.evaluate("() => performance.getEntriesByName('ddfs:first-plot')[0].startTime") / 1000

    started = time.perf_counter()
    first_plot = first_plot_after_navigation()  # cold: a new browser profile, Plotly.js not cached
    profile = page_profile(page)
    wall = time.perf_counter() - started
    warm = first_plot_after_navigation()  # warm: the same profile again, Plotly.js from the HTTP cache
    traces = page.locator(f"{PLOT} .scatterlayer .trace").count()
    duration = n / FS
    zooms = {}
    # a coarse zoom (20 % of the record: read from the overviews) and a fine one (1 %: raw samples)
    for name, (a, b) in {"coarse": (0.4, 0.6), "fine": (0.4, 0.41)}.items():
        t0 = time.perf_counter()
        with page.expect_response(lambda r: "/figures?" in r.url and "x_min=" in r.url):
            page.evaluate("([s, r]) => Plotly.relayout(document.querySelector(s), {'xaxis.range': r})", [PLOT, [a * duration, b * duration]])
        page.wait_for_function("(s) => { const t = document.querySelector(s + ' + p').textContent; return t.includes('in view') && !t.includes('loading'); }",
                               arg=PLOT)
        zooms[name] = time.perf_counter() - t0
    context.close()
    return {"first_plot_s": first_plot, "warm_first_plot_s": warm, "wall_s": wall, "zoom_s": zooms["fine"], "coarse_zoom_s": zooms["coarse"],
            "traces": traces, "largest_json": max(sizes, key=lambda s: s[1]) if sizes else ("", 0), "errors": errors, "profile": profile}


def cold_first_plot(browser, url: str) -> dict:
    """The ``ddfs:first-plot`` mark of a page opened in a new browser profile (nothing cached),
    with where its time went."""
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(url)
    page.wait_for_function("() => performance.getEntriesByName('ddfs:first-plot').length > 0", timeout=120_000)
    first = page.evaluate("() => performance.getEntriesByName('ddfs:first-plot')[0].startTime") / 1000
    profile = page_profile(page)
    profile["slowest"] = page.evaluate("""() => {
        const plot = performance.getEntriesByName('ddfs:first-plot')[0].startTime;
        return performance.getEntriesByType('resource').filter((e) => e.startTime < plot)
          .map((e) => [e.name.replace(location.origin, '').split('?')[0], Math.round(e.responseEnd - e.startTime), Math.round(e.responseEnd)])
          .sort((a, b) => b[1] - a[1]).slice(0, 3);
    }""")
    context.close()
    return {"first_plot_s": first, "profile": profile, "errors": errors}


def page_profile(page) -> dict:
    """Where a first visit's time goes: the HTML (server time to its first byte, its size), the
    requests until the first plot, the Plotly.js download, and the first plot itself."""
    return page.evaluate("""() => {
        const nav = performance.getEntriesByType('navigation')[0];
        const plot = performance.getEntriesByName('ddfs:first-plot')[0].startTime;
        const res = performance.getEntriesByType('resource').filter((e) => e.startTime < plot);
        const plotly = res.find((e) => e.name.includes('plotly'));
        return {html_ttfb_ms: nav.responseStart - nav.requestStart, html_bytes: nav.encodedBodySize, dom_ready_ms: nav.domContentLoadedEventEnd,
                requests: res.length + 1, plotly_loaded_ms: plotly ? plotly.responseEnd : null, first_plot_ms: plot};
    }""")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=2_400_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-rig-pages", action="store_true", help="time the dataset pages only (no campaign to build)")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="ddfs-bench-pages-") as tmp:
        data_dir = Path(tmp)
        t = time.perf_counter()
        big = store_record(data_dir, args.samples, "big", seed=1)
        small = store_record(data_dir, BASELINE_SAMPLES, "baseline", seed=2)
        print(f"stored {args.samples:,} x {N_CHANNELS} channels (+ time) in {time.perf_counter() - t:.1f} s")
        rig_id = None
        if not args.no_rig_pages:
            from bench.bench_campaign import build_store

            t = time.perf_counter()
            rig_id, _, job_s = build_store(data_dir)
            print(f"campaign of rig {rig_id} (18 hammer, 9 pitch, 3 sync records, 4 comparison jobs) in {time.perf_counter() - t:.1f} s")
        base, proc = start_server(data_dir)
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=shutil.which("chromium") or "/usr/bin/chromium", args=CHROMIUM_ARGS)
                measure(browser, base, small, BASELINE_SAMPLES)  # warm the server and the browser cache of plotly.min.js
                runs = {"big": [], "baseline": [], "rig": [], "campaign": []}
                if rig_id is not None:  # the server's first rig and campaign pages (sweeps, views) once before timing
                    cold_first_plot(browser, f"{base}/rigs/{rig_id}")
                    cold_first_plot(browser, f"{base}/rigs/{rig_id}/campaign")
                for _ in range(args.repeat):  # alternated, so that a busy minute costs each page alike
                    runs["baseline"].append(measure(browser, base, small, BASELINE_SAMPLES))
                    runs["big"].append(measure(browser, base, big, args.samples))
                    if rig_id is not None:
                        runs["rig"].append(cold_first_plot(browser, f"{base}/rigs/{rig_id}"))
                        runs["campaign"].append(cold_first_plot(browser, f"{base}/rigs/{rig_id}/campaign"))
                browser.close()
        finally:
            stop_server(proc)

    def median(key, which):
        return float(np.median([r[key] for r in runs[which]]))

    largest = max((r["largest_json"] for k in ("big", "baseline") for r in runs[k]), key=lambda s: s[1])
    fp_big, fp_base = median("first_plot_s", "big"), median("first_plot_s", "baseline")
    big_runs = ", ".join(f"{r['first_plot_s']:.3f}" for r in runs["big"])
    print(f"first plot (cold cache), {args.samples:,}-sample record: median {fp_big:.3f} s of {args.repeat} "
          f"(runs: {big_runs}); goal <= {GOAL_FIRST_PLOT_S} s")
    print(f"first plot, {BASELINE_SAMPLES:,}-sample baseline: median {fp_base:.3f} s; ratio big/baseline {fp_big / fp_base:.2f} (goal <= {GOAL_RATIO})")
    print(f"first plot with Plotly.js cached (second visit): big {median('warm_first_plot_s', 'big'):.3f} s, "
          f"baseline {median('warm_first_plot_s', 'baseline'):.3f} s")
    print(f"zoom refetch + redraw, big record: coarse (20 %, overviews) median {median('coarse_zoom_s', 'big'):.3f} s, "
          f"fine (1 %, raw samples) {median('zoom_s', 'big'):.3f} s; baseline {median('zoom_s', 'baseline'):.3f} s")
    for which in ("baseline", "big", "rig", "campaign"):
        if not runs[which]:
            continue
        p = runs[which][len(runs[which]) // 2]["profile"]
        print(f"cold visit, {which}: HTML {p['html_bytes']:,} bytes, server time to first byte {p['html_ttfb_ms']:.0f} ms; "
              f"DOM ready {p['dom_ready_ms']:.0f} ms; Plotly.js loaded {p['plotly_loaded_ms'] or 0:.0f} ms; "
              f"{p['requests']} requests before the first plot at {p['first_plot_ms']:.0f} ms"
              + (f"; slowest (path, ms, ended at ms): {p['slowest']}" if p.get("slowest") else ""))
    ok_pages = True
    for which, label in (("rig", "rig page"), ("campaign", "campaign page")):
        if not runs[which]:
            continue
        fp = median("first_plot_s", which)
        each = ", ".join(f"{r['first_plot_s']:.3f}" for r in runs[which])
        ok = fp <= GOAL_FIRST_PLOT_S and fp / fp_base <= GOAL_RATIO
        ok_pages &= ok
        print(f"first plot (cold cache), {label}: median {fp:.3f} s (runs: {each}); ratio to the baseline {fp / fp_base:.2f}; "
              f"goal <= {GOAL_FIRST_PLOT_S} s and <= {GOAL_RATIO} x: {'met' if ok else 'NOT MET'}")
    print(f"traces drawn: {runs['big'][0]['traces']} (expected {N_CHANNELS})")
    print(f"largest JSON or HTML response of the dataset pages: {largest[1]:,} bytes ({largest[0]}); goal <= {GOAL_JSON_BYTES:,}")
    errors = [e for rs in runs.values() for r in rs for e in r["errors"]]
    print(f"console errors: {len(errors)}" + (f" e.g. {errors[0]}" if errors else ""))
    ok = fp_big <= GOAL_FIRST_PLOT_S and fp_big / fp_base <= GOAL_RATIO and largest[1] <= GOAL_JSON_BYTES and not errors and ok_pages
    print("goals met" if ok else "GOALS NOT MET")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
