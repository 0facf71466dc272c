"""``modal_extract`` view: the warnings (why modes may be missing), the identified modes with their
spread over the stable orders, MPC and MPD, the auto-MAC of the modes, the stabilisation diagram
(poles per model order, fully stable ones marked, the selected modes as lines; every pole carries
its damping ratio so the page can pick it) and the measured against the fitted FRF.

The click-to-pick interaction on the diagram is UI and lives in ``frontend/static/js/pole_picking.js``:
it reads the poles' frequency, order and damping from the figure data built here."""

from __future__ import annotations

import numpy as np

from ddfs.jobs.kinds.modal_extract import ExtractedModeOut, ModalExtractResult, PoleOut
from ddfs.pages.figures import summary
from ddfs.pages.figures.spec import Link, Table, ViewJob, Views, axis, colour, column, drawn, figure
from ddfs.pages.figures.units import PERCENT, decibels
from ddfs.services.dynamics import UNITS as FRF_UNITS


def _stabilisation(r: ModalExtractResult):
    stable, other = [], []
    for o in r.stabilisation.orders:
        for p in o.poles:
            (stable if p.stable_frequency and p.stable_damping and p.stable_shape else other).append((p.frequency_hz, o.order, p.damping_ratio))
    if not stable and not other:
        return None
    # customdata: the damping ratio of each pole, what a pick on the page sends back with the frequency.
    traces = [{"type": "scatter", "mode": "markers", "name": f"{name} poles", "x": [p[0] for p in pts], "y": [p[1] for p in pts],
               "customdata": [p[2] for p in pts], "marker": {"color": colour(c), "symbol": sym, "size": 6},
               "hovertemplate": "%{x:.2f} Hz, order %{y}, damping ratio %{customdata:.4f}<extra></extra>"}
              for name, pts, c, sym in (("fully stable", stable, "measured", "circle"), ("not stable", other, "neutral", "x")) if pts]
    lines = [{"type": "line", "xref": "x", "yref": "paper", "x0": m.frequency_hz, "x1": m.frequency_hz, "y0": 0, "y1": 1,
              "line": {"color": colour("selected"), "width": 2}} for m in r.modes]
    traces.append({"type": "scatter", "mode": "lines", "name": "selected modes", "x": [None], "y": [None],
                   "line": {"color": colour("selected"), "width": 2}})
    return figure("stabilisation", "Stabilisation diagram", traces, x=axis("frequency", model=PoleOut, field="frequency_hz"),
                  y=axis("model order", ""), shapes=lines)


def _frf_fit(r: ModalExtractResult):
    fit = r.frf_fit
    if fit is None:
        return None
    db = {name: drawn(decibels(np.asarray(re) + 1j * np.asarray(im)))
          for name, re, im in (("measured", fit.measured_re, fit.measured_im), ("fitted", fit.fitted_re, fit.fitted_im))}
    traces = [{"type": "scatter", "mode": "lines", "name": "measured", "x": fit.frequency_hz, "y": db["measured"],
               "line": {"color": colour("measured"), "width": 1.3}},
              {"type": "scatter", "mode": "lines", "name": "fitted modes", "x": fit.frequency_hz, "y": db["fitted"],
               "line": {"color": colour("model"), "width": 2, "dash": "dash"}}]
    unit = FRF_UNITS.get(r.frf_kind or "")
    return figure("frf_fit", f"FRF fit, channel {fit.channel}", traces, height=400, x=axis("frequency", "Hz"),
                  y=axis(f"|H| of {fit.channel}" + (f" ({r.frf_kind})" if r.frf_kind else ""), f"dB re 1 {unit}" if unit else "dB"))


def _auto_mac(r: ModalExtractResult) -> Table | None:
    if len(r.auto_mac) < 2:
        return None
    n = len(r.auto_mac)
    return Table(id="auto_mac", title="Auto-MAC of the modes (a large off-diagonal value: two poles for one mode, or a spurious one)",
                 columns=[column("mode", "Mode")] + [column(f"m{j + 1}", f"Mode {j + 1}", unit="", digits=3) for j in range(n)],
                 rows=[{"mode": i + 1, **{f"m{j + 1}": v for j, v in enumerate(row)}} for i, row in enumerate(r.auto_mac)])


def build(job: ViewJob) -> Views:
    r: ModalExtractResult = job.result
    modes = Table(id="modes", title=f"Identified modes ({r.stabilisation.method}, {r.stabilisation.selection} selection)",
                  columns=[column("mode", "Mode"), column("frequency_hz", "Frequency", model=ExtractedModeOut, digits=6),
                           column("frequency_std_hz", "Frequency spread", model=ExtractedModeOut, digits=2),
                           column("damping_percent", "Damping ratio", unit=PERCENT.unit, digits=3),
                           column("damping_std_percent", "Damping spread", unit=PERCENT.unit, digits=2),
                           column("n_stable_orders", "Stable orders", model=ExtractedModeOut),
                           column("mpc", "MPC", model=ExtractedModeOut, digits=3), column("mpd_deg", "MPD", model=ExtractedModeOut, digits=2)],
                  rows=[{"mode": k + 1, "frequency_hz": m.frequency_hz, "frequency_std_hz": m.frequency_std_hz,
                         "damping_percent": PERCENT(m.damping_ratio), "damping_std_percent": PERCENT(m.damping_std),
                         "n_stable_orders": m.n_stable_orders, "mpc": m.mpc, "mpd_deg": m.mpd_deg}
                        for k, m in enumerate(r.modes)],
                  note="Spreads are standard deviations over the stable orders of each mode's column of the diagram.")
    tables = [modes, _auto_mac(r), summary.fields_table(r, id="summary", title="Extraction")]
    figures = [f for f in (_stabilisation(r), _frf_fit(r)) if f]
    links = [Link(href=f"/jobs/{r.from_job_id}", text=f"poles picked on the diagram of job {r.from_job_id}")] if r.from_job_id else []
    return Views(figures=figures, tables=[t for t in tables if t], notes=list(r.warnings), links=links)
