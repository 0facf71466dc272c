"""``modal_extract`` view: the warnings (why modes may be missing), the identified modes with their
spread over the stable orders, MPC and MPD, the candidates the data did not confirm (each with its
verdict, the tests it failed and its quality record), the quality record of every mode, the auto-MAC
of the modes, the stabilisation diagram (poles per model order, fully stable ones marked, the
selected modes as lines and the candidates as dotted ones; every pole carries its damping ratio so
the page can pick it) and the measured against the fitted FRF.

The click-to-pick interaction on the diagram is UI and lives in ``frontend/static/js/pole_picking.js``:
it reads the poles' frequency, order and damping from the figure data built here, and which trace
holds the fully stable poles from the trace's ``meta`` (:data:`STABLE_META`): a click snaps to the
nearest fully stable pole."""

from __future__ import annotations

import numpy as np

from ddfs.jobs.kinds.modal_extract import ExtractedModeOut, ModalExtractResult, ModeQualityOut, PoleOut
from ddfs.pages.figures import summary
from ddfs.pages.figures.spec import Link, Table, ViewJob, Views, axis, colour, column, drawn, figure
from ddfs.pages.figures.units import PERCENT, decibels
from ddfs.services.dynamics import UNITS as FRF_UNITS


#: ``meta`` of the diagram's trace of fully stable poles and of the others (pole_picking.js reads them).
STABLE_META = "poles: fully stable"
OTHER_META = "poles: not stable"


def _stabilisation(r: ModalExtractResult):
    stable, other = [], []
    for o in r.stabilisation.orders:
        for p in o.poles:
            (stable if p.stable_frequency and p.stable_damping and p.stable_shape else other).append((p.frequency_hz, o.order, p.damping_ratio))
    if not stable and not other:
        return None
    # customdata: the damping ratio of each pole, what a pick on the page sends back with the frequency.
    traces = [{"type": "scatter", "mode": "markers", "name": f"{name} poles", "x": [p[0] for p in pts], "y": [p[1] for p in pts],
               "customdata": [p[2] for p in pts], "marker": {"color": colour(c), "symbol": sym, "size": 6}, "meta": meta,
               "hovertemplate": "%{x:.2f} Hz, order %{y}, damping ratio %{customdata:.4f}<extra></extra>"}
              for name, pts, c, sym, meta in (("fully stable", stable, "measured", "circle", STABLE_META),
                                              ("not stable", other, "neutral", "x", OTHER_META)) if pts]
    lines = [{"type": "line", "xref": "x", "yref": "paper", "x0": m.frequency_hz, "x1": m.frequency_hz, "y0": 0, "y1": 1,
              "line": {"color": colour("selected"), "width": 2}} for m in r.modes]
    lines += [{"type": "line", "xref": "x", "yref": "paper", "x0": c.frequency_hz, "x1": c.frequency_hz, "y0": 0, "y1": 1,
               "line": {"color": colour("neutral"), "width": 1.5, "dash": "dot"}} for c in r.candidates]
    traces.append({"type": "scatter", "mode": "lines", "name": "selected modes", "x": [None], "y": [None],
                   "line": {"color": colour("selected"), "width": 2}})
    if r.candidates:
        traces.append({"type": "scatter", "mode": "lines", "name": "candidates, not confirmed", "x": [None], "y": [None],
                       "line": {"color": colour("neutral"), "width": 1.5, "dash": "dot"}})
    return figure("stabilisation", "Stabilisation diagram", traces, x=axis("frequency", model=PoleOut, field="frequency_hz"),
                  y=axis("model order", ""), shapes=lines,
                  note="A click picks the fully stable pole nearest to it (the page says which it took).")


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


def _quality_columns() -> list:
    return [column("n_stable_orders", "Stable orders", model=ModeQualityOut), column("span_orders", "Orders spanned", model=ModeQualityOut),
            column("mpc", "MPC", model=ModeQualityOut, digits=3), column("mpd_deg", "MPD", model=ModeQualityOut, digits=2),
            column("contribution", "Contribution (noise lines)", model=ModeQualityOut, digits=3),
            column("share_percent", "Share of the summed FRF", unit=PERCENT.unit, digits=3),
            column("indicator_peak_db", "Indicator peak", model=ModeQualityOut, digits=3),
            column("coherence", "Coherence", model=ModeQualityOut, digits=3)]


def _quality_cells(q: ModeQualityOut | None) -> dict:
    if q is None:
        return {}
    return {"n_stable_orders": q.n_stable_orders, "span_orders": q.span_orders, "mpc": q.mpc, "mpd_deg": q.mpd_deg,
            "contribution": q.contribution, "share_percent": PERCENT(q.share), "indicator_peak_db": q.indicator_peak_db,
            "coherence": q.coherence}


def _candidates(r: ModalExtractResult) -> Table | None:
    """The stable columns the data did not confirm: not modes, listed with why and what was measured
    of them, so that nothing is dropped silently (and none of them is drawn as measured elsewhere)."""
    if not r.candidates:
        return None
    return Table(id="candidates", title=f"Candidates the data did not confirm ({len(r.candidates)}): not modes",
                 columns=[column("frequency_hz", "Frequency", model=ExtractedModeOut, digits=6),
                          column("damping_percent", "Damping ratio", unit=PERCENT.unit, digits=3),
                          column("verdict", "Verdict"), column("reasons", "Why not a mode"), *_quality_columns()],
                 rows=[{"frequency_hz": c.frequency_hz, "damping_percent": PERCENT(c.damping_ratio), "verdict": c.verdict,
                        "reasons": "; ".join(c.reasons) or "–", **_quality_cells(c.quality)} for c in r.candidates],
                 note="Stable columns of the diagram (or of a local diagram at a peak the modes did not explain) that failed a "
                      "test of the measured FRFs (contribution, indicator peak or "
                      "share, coherence, a split resonance, the refinement's bounds). They stay here: the rig page, the campaign "
                      "and modal_compare use the modes only.")


def _mode_quality(r: ModalExtractResult) -> Table | None:
    """What the diagram and the data say of each reported mode (the record its acceptance rests on)."""
    rows = [{"mode": k + 1, "frequency_hz": m.frequency_hz, "verdict": m.verdict, "reasons": "; ".join(m.reasons) or "–",
             **_quality_cells(m.quality)} for k, m in enumerate(r.modes) if m.quality is not None]
    if not rows:
        return None
    # A mode's reasons say how the peak search found it, or which tests a picked pole failed.
    return Table(id="mode_quality", title="Quality record of the modes", collapsed=True,
                 columns=[column("mode", "Mode"), column("frequency_hz", "Frequency", model=ExtractedModeOut, digits=6),
                          column("verdict", "Verdict"), column("reasons", "Notes"), *_quality_columns()], rows=rows)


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
                  note="Spreads are standard deviations over the stable orders of each mode's column of the diagram (of a local "
                       "diagram for a mode found by the peak search: its notes in the quality record say so).")
    tables = [modes, _candidates(r), _mode_quality(r), _auto_mac(r), summary.fields_table(r, id="summary", title="Extraction", skip=("warnings",))]
    figures = [f for f in (_stabilisation(r), _frf_fit(r)) if f]
    links = [Link(href=f"/jobs/{r.from_job_id}", text=f"poles picked on the diagram of job {r.from_job_id}")] if r.from_job_id else []
    return Views(figures=figures, tables=[t for t in tables if t], notes=list(r.warnings), links=links)
