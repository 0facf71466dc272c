"""``modal_compare`` view: Table 4's layout per configuration and model case, the error summary,
the Z_g / X_g trends of the model modes with the measured points on them, the held-out
prediction, and the measured FRFs beside each model's."""

from __future__ import annotations

import numpy as np

from ddfs.jobs.kinds.modal_compare import ComparisonRowOut, ErrorSummary, FrfOverlay, ModalCompareResult, TrendOut
from ddfs.pages.figures.spec import Column, Figure, Table, ViewJob, Views, axis, colour, figure
from ddfs.pages.theme import MODEL_MEANING


def _case(model: str, revision) -> str:
    return f"{model} r{revision}" if revision is not None else model


def _percent(x: float | None) -> float | None:
    return None if x is None else 100 * x


def _summary_table(rows: list[ErrorSummary], *, id: str, title: str) -> Table:
    extra = [Column(key="stage", label="Stage"), Column(key="fitted", label="Fitted on")] if any(r.stage for r in rows) else []
    return Table(id=id, title=title, columns=[Column(key="case", label="Model case"), *extra, Column(key="n", label="Pairs"),
                                              Column(key="max_error", label="Max error", unit="%", digits=3),
                                              Column(key="mean_error", label="Mean error", unit="%", digits=3),
                                              Column(key="unpaired", label="Unpaired")],
                 rows=[{"case": _case(r.model, r.revision), "stage": r.stage, "fitted": r.fitted, "n": r.n, "max_error": _percent(r.max_error),
                        "mean_error": _percent(r.mean_error), "unpaired": r.unpaired} for r in rows])


def _rows_table(rows: list[ComparisonRowOut], *, id: str, title: str) -> Table:
    fitted = any(r.fitted is not None for r in rows)
    return Table(id=id, title=title, columns=[
        Column(key="Z_g", label="Z_g", unit="m", digits=4), Column(key="X_g", label="X_g", unit="m", digits=4),
        Column(key="case", label="Model case"), Column(key="mode", label="Mode"), Column(key="name", label="Name"),
        Column(key="measured_hz", label="Measured", unit="Hz", digits=5), Column(key="model_hz", label="Model", unit="Hz", digits=5),
        Column(key="error", label="Error", unit="%", digits=3), Column(key="mac", label="MAC", unit="", digits=3),
        *([Column(key="fitted", label="Fitted on")] if fitted else [])],
        rows=[{"Z_g": r.Z_g, "X_g": r.X_g, "case": _case(r.model, r.revision), "mode": r.mode, "name": r.name, "measured_hz": r.measured_hz,
               "model_hz": r.model_hz, "error": _percent(r.relative_error), "mac": r.mac, "fitted": r.fitted} for r in rows])


def _trend_figures(trends: list[TrendOut]) -> list[Figure]:
    out = []
    for axis_name in ("Z_g", "X_g"):
        curves = [t for t in trends if t.axis == axis_name]
        if not curves:
            continue
        traces = []
        for t in curves:
            fixed = ", ".join(f"{k} = {v:g} m" for k, v in t.fixed.items())
            traces.append({"type": "scatter", "mode": "lines", "name": f"{_case(t.model, t.revision)}: {t.name} ({fixed})",
                           "x": t.values_m, "y": t.frequency_hz, "line": {"color": colour(MODEL_MEANING.get(t.model, "model")), "width": 1.8}})
            if t.measured:
                traces.append({"type": "scatter", "mode": "markers", "name": f"measured, {t.name}", "showlegend": False,
                               "x": [getattr(p, axis_name) for p in t.measured], "y": [p.measured_hz for p in t.measured],
                               "marker": {"color": colour("measured"), "size": 8}})
        out.append(figure(f"trend-{axis_name}", f"Natural frequencies against {axis_name}", traces, height=460,
                          x=axis(axis_name, model=TrendOut, field="values_m"), y=axis("natural frequency", model=TrendOut, field="frequency_hz")))
    return out


def _db(re: list[float], im: list[float]) -> list[float]:
    return (20 * np.log10(np.maximum(np.hypot(re, im), np.finfo(float).tiny))).tolist()


def _overlay_figure(k: int, ov: FrfOverlay) -> Figure:
    traces = [{"type": "scatter", "mode": "lines", "name": "measured", "x": ov.frequency_hz, "y": _db(ov.measured_re, ov.measured_im),
               "line": {"color": colour("measured"), "width": 1.3}}]
    for m in ov.models:
        traces.append({"type": "scatter", "mode": "lines", "name": _case(m.model, m.revision), "x": ov.frequency_hz, "y": _db(m.re, m.im),
                       "line": {"color": colour(MODEL_MEANING.get(m.model, "model")), "width": 1.8, "dash": "dash"}})
    lines = [{"type": "line", "xref": "x", "yref": "paper", "x0": f, "x1": f, "y0": 0, "y1": 1, "line": {"color": colour("selected"), "width": 1}}
             for f in ov.modes_hz]
    return figure(f"frf-{k}", f"FRF {ov.output}/{ov.input} at Z_g = {ov.Z_g:g} m, X_g = {ov.X_g:g} m (dataset {ov.dataset_id})", traces,
                  height=380, x=axis("frequency", model=FrfOverlay, field="frequency_hz"), y=axis(f"|{ov.quantity}|", f"dB re 1 {ov.unit}"),
                  shapes=lines)


def build(job: ViewJob) -> Views:
    r: ModalCompareResult = job.result
    tables = [_summary_table(r.summary, id="summary", title="Error per model case"),
              _rows_table(r.rows, id="rows", title="Measured modes against the model (Table 4's layout)")]
    if r.prediction is not None:
        tables += [_summary_table(r.prediction.summary, id="prediction-summary", title="Prediction at held-out configurations"),
                   _rows_table(r.prediction.rows, id="prediction-rows", title="Updated model against every configuration")]
    figures = _trend_figures(r.trends) + [_overlay_figure(k, ov) for k, ov in enumerate(r.frf_overlays)]
    return Views(figures=figures, tables=tables, notes=list(r.notes))
