"""``modal_extract`` view: identified modes, the stabilisation diagram (poles per model order,
stable ones marked, the selected modes as lines) and the measured against the fitted FRF."""

from __future__ import annotations

import numpy as np

from ddfs.jobs.kinds.modal_extract import ExtractedModeOut, ModalExtractResult, PoleOut
from ddfs.pages.figures import summary
from ddfs.pages.figures.spec import Table, ViewJob, Views, axis, colour, column, figure


def _stabilisation(r: ModalExtractResult):
    stable, other = [], []
    for o in r.stabilisation.orders:
        for p in o.poles:
            (stable if p.stable_frequency and p.stable_damping and p.stable_shape else other).append((p.frequency_hz, o.order))
    if not stable and not other:
        return None
    traces = [{"type": "scatter", "mode": "markers", "name": f"{name} poles", "x": [p[0] for p in pts], "y": [p[1] for p in pts],
               "marker": {"color": colour(c), "symbol": sym, "size": 6}, "hovertemplate": "%{x:.2f} Hz, order %{y}<extra></extra>"}
              for name, pts, c, sym in (("stable", stable, "measured", "circle"), ("not stable", other, "neutral", "x")) if pts]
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
    db = {name: (20 * np.log10(np.maximum(np.hypot(re, im), np.finfo(float).tiny))).tolist()
          for name, re, im in (("measured", fit.measured_re, fit.measured_im), ("fitted", fit.fitted_re, fit.fitted_im))}
    traces = [{"type": "scatter", "mode": "lines", "name": "measured", "x": fit.frequency_hz, "y": db["measured"],
               "line": {"color": colour("measured"), "width": 1.3}},
              {"type": "scatter", "mode": "lines", "name": "fitted modes", "x": fit.frequency_hz, "y": db["fitted"],
               "line": {"color": colour("model"), "width": 2, "dash": "dash"}}]
    return figure("frf_fit", f"FRF fit, channel {fit.channel}", traces, height=400, x=axis("frequency", "Hz"),
                  y=axis(f"|H| of {fit.channel}", f"dB re 1 {r.frf_kind} unit"))


def build(job: ViewJob) -> Views:
    r: ModalExtractResult = job.result
    modes = Table(id="modes", title=f"Identified modes ({r.stabilisation.method})",
                  columns=[column("mode", "Mode"), column("frequency_hz", "Frequency", model=ExtractedModeOut, digits=5),
                           column("damping_percent", "Damping ratio", unit="%", digits=3), column("mpc", "MPC", model=ExtractedModeOut, digits=3)],
                  rows=[{"mode": k + 1, "frequency_hz": m.frequency_hz, "damping_percent": 100 * m.damping_ratio, "mpc": m.mpc}
                        for k, m in enumerate(r.modes)])
    tables = [modes, summary.fields_table(r, id="summary", title="Extraction")]
    figures = [f for f in (_stabilisation(r), _frf_fit(r)) if f]
    return Views(figures=figures, tables=[t for t in tables if t])
