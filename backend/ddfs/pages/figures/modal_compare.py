"""``modal_compare`` views: natural frequencies against Z_g and X_g (model lines per tracked
mode, both models, revisions toggled in the legend; measured markers), Table 4's layout per
model case, a MAC matrix per configuration, the error of held-out predictions, and the FRF
overlays (measured against each model at the same configuration and points, modes marked)."""

from __future__ import annotations

import numpy as np

from ddfs.jobs.kinds.modal_compare import ComparisonRowOut, ModalCompareResult
from ddfs.pages.figures.spec import MODEL_TITLE, Column, Figure, Table, ViewJob, Views, axis, colour, drawn, figure
from ddfs.pages.theme import MODEL_MEANING

_DASHES = ("solid", "dash", "dot", "dashdot", "longdash")




def case_label(model: str, revision) -> str:
    return f"{MODEL_TITLE.get(model, model)}, rev. {revision}"


def _dash(r: ModalCompareResult, revision) -> str:
    revisions = list(dict.fromkeys(c.revision for c in r.cases))
    return _DASHES[revisions.index(revision) % len(_DASHES)] if revision in revisions else "solid"


def _trend_figures(r: ModalCompareResult) -> list[Figure]:
    figures = []
    keys = sorted({(t.axis, tuple(t.fixed.items())) for t in r.trends}, key=lambda k: (k[0] != "Z_g", k[1]))
    first_paper = next((c for c in r.cases if c.model == "paper"), r.cases[0] if r.cases else None)
    for ax, fixed in keys:
        other, value = fixed[0]
        curves = [t for t in r.trends if t.axis == ax and tuple(t.fixed.items()) == fixed]
        traces, seen = [], set()
        for t in curves:
            group = case_label(t.model, t.revision)
            traces.append({
                "type": "scatter", "mode": "lines", "name": group, "legendgroup": group, "showlegend": group not in seen,
                "x": drawn(1e3 * np.asarray(t.values_m)), "y": drawn(t.frequency_hz),
                "line": {"color": colour(MODEL_MEANING.get(t.model, "model")), "dash": _dash(r, t.revision), "width": 1.8},
                "hovertemplate": f"{t.name}<br>{ax} %{{x:.1f}} mm: %{{y:.2f}} Hz<extra>{group}</extra>"})
            seen.add(group)
        # measured markers: every measured mode at this fixed coordinate (from one case's pairing)
        pts = [p for p in r.pairings if first_paper and p.model == first_paper.model and p.revision == first_paper.revision
               and abs(getattr(p, other) - value) < 1e-9]
        xs = [1e3 * getattr(p, ax) for p in pts for f in p.measured_hz if f > 0]
        ys = [f for p in pts for f in p.measured_hz if f > 0]
        traces.append({"type": "scatter", "mode": "markers", "name": "measured", "x": drawn(xs), "y": drawn(ys),
                       "marker": {"color": colour("measured"), "size": 9, "symbol": "circle"},
                       "hovertemplate": f"{ax} %{{x:.1f}} mm: %{{y:.2f}} Hz<extra>measured</extra>"})
        what = "height Z_g" if ax == "Z_g" else "offset X_g"
        figures.append(figure(f"trend_{ax}_{other}_{1e3 * value:.0f}", f"Natural frequencies against the centre-of-gravity {what} "
                              f"({other} = {1e3 * value:.0f} mm)", traces,
                              x=axis(f"centre-of-gravity {ax}", "mm"), y=axis("natural frequency", "Hz"),
                              note="Lines: model modes tracked by MAC along the axis; markers: measured modes. "
                                   "Click a legend entry to hide or show a model revision."))
    return figures


def _table4(r: ModalCompareResult) -> list[Table]:
    tables = []
    for case in r.cases:
        rows = [x for x in r.rows if x.model == case.model and x.revision == case.revision]
        tables.append(Table(id=f"table4_{case.model}_{case.revision}", title=f"Table 4 layout: {case_label(case.model, case.revision)}",
                            columns=[Column(key="Z_g_mm", label="Z_g", unit="mm", digits=4), Column(key="X_g_mm", label="X_g", unit="mm", digits=4),
                                     Column(key="mode", label="Mode"), Column(key="name", label="Mode of vibration (model)"),
                                     Column(key="model_hz", label="Prediction natural frequency", unit="Hz", digits=5),
                                     Column(key="measured_hz", label="Experiment natural frequency", unit="Hz", digits=5),
                                     Column(key="error_percent", label="Relative error", unit="%", digits=3),
                                     Column(key="mac", label="MAC", unit="", digits=3)],
                            rows=[{"Z_g_mm": 1e3 * x.Z_g, "X_g_mm": 1e3 * x.X_g, "mode": x.mode, "name": x.name, "model_hz": x.model_hz,
                                   "measured_hz": x.measured_hz,
                                   "error_percent": None if x.relative_error is None else 100 * x.relative_error, "mac": x.mac}
                                  for x in rows],
                            note="Relative error = |model - measured| / measured, as in the paper's Table 4."))
    return tables


def _summary(r: ModalCompareResult) -> Table:
    return Table(id="summary", title="Error per model and revision", columns=[
        Column(key="case", label="Model"), Column(key="n", label="Paired modes"),
        Column(key="max", label="Max error", unit="%", digits=3), Column(key="mean", label="Mean error", unit="%", digits=3),
        Column(key="unpaired", label="Unpaired measured modes")],
        rows=[{"case": case_label(s.model, s.revision), "n": s.n, "max": None if s.max_error is None else 100 * s.max_error,
               "mean": None if s.mean_error is None else 100 * s.mean_error, "unpaired": s.unpaired} for s in r.summary])


def _mac_figures(r: ModalCompareResult) -> list[Figure]:
    """The MAC matrix of each configuration for the first 5-DOF case, drawn as coloured
    squares (a scatter, so that the pages' and the reports' basic Plotly bundle draws it)."""
    case = next((c for c in r.cases if c.model == "paper"), None)
    out = []
    for p in r.pairings:
        if case is None or p.model != case.model or p.revision != case.revision or p.mac_matrix is None:
            continue
        xs, ys, vals, text = [], [], [], []
        for a, i in enumerate(p.measured_rows):
            for b, j in enumerate(p.model_columns):
                xs.append(f"{p.model_names[j]} {p.model_hz[j]:.1f} Hz")
                ys.append(f"{p.measured_hz[i]:.1f} Hz")
                vals.append(round(p.mac_matrix[a][b], 3))
                text.append(f"MAC {p.mac_matrix[a][b]:.3f}" + (" (paired)" if p.model_index[i] == j else ""))
        paired_x = [f"{p.model_names[p.model_index[i]]} {p.model_hz[p.model_index[i]]:.1f} Hz" for i in p.measured_rows if p.model_index[i] is not None]
        paired_y = [f"{p.measured_hz[i]:.1f} Hz" for i in p.measured_rows if p.model_index[i] is not None]
        traces = [{"type": "scatter", "mode": "markers", "name": "MAC", "x": xs, "y": ys, "text": text, "showlegend": False,
                   "hovertemplate": "%{y} against %{x}: %{text}<extra></extra>",
                   "marker": {"symbol": "square", "size": 34, "color": vals, "cmin": 0, "cmax": 1, "colorscale": "Blues",
                              "showscale": True, "colorbar": {"title": {"text": "MAC (–)"}}}},
                  {"type": "scatter", "mode": "markers", "name": "paired", "x": paired_x, "y": paired_y,
                   "marker": {"symbol": "square-open", "size": 38, "color": colour("model"), "line": {"width": 2}}}]
        out.append(figure(f"mac_{1e3 * p.Z_g:.0f}_{1e3 * p.X_g:.0f}",
                          f"MAC, measured against {case_label(case.model, case.revision)} at Z_g = {1e3 * p.Z_g:.0f} mm, X_g = {1e3 * p.X_g:.0f} mm",
                          traces, height=320, x=axis("model mode", None, type="category"), y=axis("measured mode", None, type="category")))
    return out


def _prediction(r: ModalCompareResult) -> tuple[list[Table], list[Figure]]:
    pred = r.prediction
    if pred is None:
        return [], []
    fit_on = ", ".join(f"(Z_g {1e3 * c['Z_g']:.0f} mm, X_g {1e3 * c['X_g']:.0f} mm)" for c in pred.fit_on)
    summary = Table(id="prediction_summary", title="Prediction at configurations the model never saw", columns=[
        Column(key="stage", label="Model"), Column(key="set", label="Configurations"), Column(key="n", label="Modes"),
        Column(key="max", label="Max error", unit="%", digits=3), Column(key="mean", label="Mean error", unit="%", digits=3)],
        rows=[{"stage": "updated" if s.stage == "after" else "before updating", "set": "fitted" if s.fitted else "held out",
               "n": s.n, "max": None if s.max_error is None else 100 * s.max_error,
               "mean": None if s.mean_error is None else 100 * s.mean_error}
              for s in sorted(pred.summary, key=lambda s: (s.stage != "before", not s.fitted))],
        note=f"Updated on {fit_on}; the held-out rows are predictions.")
    params = Table(id="prediction_parameters", title="Updated parameters", columns=[
        Column(key="parameter", label="Parameter"), Column(key="initial", label="Start", digits=5),
        Column(key="fitted", label="Updated", digits=5), Column(key="change", label="Change", unit="%", digits=3)],
        rows=[{"parameter": n, "initial": pred.initial.get(n), "fitted": v,
               "change": 100 * (v - pred.initial[n]) / pred.initial[n] if pred.initial.get(n) else None} for n, v in pred.parameters.items()])
    every = Table(id="prediction_rows", title="The updated model at every configuration", columns=[
        Column(key="Z_g_mm", label="Z_g", unit="mm", digits=4), Column(key="X_g_mm", label="X_g", unit="mm", digits=4),
        Column(key="set", label="Configuration"), Column(key="mode", label="Mode"), Column(key="name", label="Mode of vibration (model)"),
        Column(key="measured_hz", label="Measured", unit="Hz", digits=5), Column(key="before_hz", label="Before updating", unit="Hz", digits=5),
        Column(key="model_hz", label="Updated", unit="Hz", digits=5), Column(key="error_percent", label="Error after", unit="%", digits=3)],
        rows=[{"Z_g_mm": 1e3 * x.Z_g, "X_g_mm": 1e3 * x.X_g, "set": "fitted" if x.fitted else "held out", "mode": x.mode, "name": x.name,
               "measured_hz": x.measured_hz, "before_hz": b.model_hz, "model_hz": x.model_hz,
               "error_percent": None if x.relative_error is None else 100 * x.relative_error}
              for x, b in zip(pred.rows, pred.before)])
    traces = []
    top = max([x.measured_hz for x in pred.rows] + [x.model_hz or 0 for x in pred.rows + pred.before], default=1.0)
    traces.append({"type": "scatter", "mode": "lines", "name": "model = measured", "x": [0, top], "y": [0, top], "hoverinfo": "skip",
                   "line": {"color": colour("neutral"), "dash": "dot", "width": 1}})
    for rows, stage, meaning in ((pred.before, "before updating", "neutral"), (pred.rows, "updated", "model")):
        for fitted, symbol in ((True, "circle"), (False, "diamond-open")):
            sel = [x for x in rows if x.fitted is fitted and x.model_hz is not None]
            traces.append({"type": "scatter", "mode": "markers", "name": f"{stage}, {'fitted' if fitted else 'held out'}",
                           "x": drawn([x.measured_hz for x in sel]), "y": drawn([x.model_hz for x in sel]),
                           "marker": {"color": colour(meaning), "symbol": symbol, "size": 9}})
    fig = figure("prediction", "Model against measured frequency, fitted and held-out configurations", traces,
                 x=axis("measured frequency", model=ComparisonRowOut, field="measured_hz"), y=axis("model frequency", model=ComparisonRowOut, field="model_hz"))
    return [summary, every, params], [fig]


def _frf_figures(r: ModalCompareResult) -> list[Figure]:
    out = []
    for ov in r.frf_overlays:
        f = ov.frequency_hz
        H = np.asarray(ov.measured_re) + 1j * np.asarray(ov.measured_im)
        tiny = np.finfo(float).tiny

        def db(h):
            return drawn(20 * np.log10(np.maximum(np.abs(h), tiny)))

        def phase(h):
            return drawn(np.degrees(np.angle(h)))

        traces = [{"type": "scatter", "mode": "lines", "name": "measured", "legendgroup": "measured", "x": drawn(f), "y": db(H),
                   "line": {"color": colour("measured"), "width": 1.3}},
                  {"type": "scatter", "mode": "lines", "name": "measured", "legendgroup": "measured", "showlegend": False,
                   "x": drawn(f), "y": phase(H), "yaxis": "y2", "line": {"color": colour("measured"), "width": 1.3}},
                  {"type": "scatter", "mode": "lines", "name": "coherence", "x": drawn(f), "y": drawn(ov.coherence), "yaxis": "y3",
                   "line": {"color": colour("neutral"), "width": 1}}]
        for m in ov.models:
            Hm = np.asarray(m.re) + 1j * np.asarray(m.im)
            group = case_label(m.model, m.revision)
            style = {"color": colour(MODEL_MEANING.get(m.model, "model")), "width": 1.6, "dash": _dash(r, m.revision)}
            traces.append({"type": "scatter", "mode": "lines", "name": group, "legendgroup": group, "x": drawn(f), "y": db(Hm), "line": style})
            traces.append({"type": "scatter", "mode": "lines", "name": group, "legendgroup": group, "showlegend": False,
                           "x": drawn(f), "y": phase(Hm), "yaxis": "y2", "line": style})
        shapes = [{"type": "line", "xref": "x", "yref": "paper", "x0": fm, "x1": fm, "y0": 0, "y1": 1,
                   "line": {"color": colour("selected"), "width": 1, "dash": "dot"}} for fm in ov.modes_hz]
        traces.append({"type": "scatter", "mode": "lines", "name": "identified modes", "x": [None], "y": [None],
                       "line": {"color": colour("selected"), "width": 1, "dash": "dot"}})
        out.append(figure(
            f"frf_{ov.dataset_id}", f"FRF {ov.output} / {ov.input} ({ov.quantity}), dataset {ov.dataset_id} at "
            f"Z_g = {1e3 * ov.Z_g:.0f} mm, X_g = {1e3 * ov.X_g:.0f} mm", traces, height=560,
            x=axis("frequency", "Hz"), y=axis("|H|", f"dB re 1 {ov.unit}", domain=[0.45, 1.0]), shapes=shapes,
            yaxis2=axis("phase", "deg", domain=[0.17, 0.41], range=[-180, 180]),
            yaxis3=axis("coherence", "", domain=[0.0, 0.13], range=[0, 1.05])))
    return out


def build(job: ViewJob) -> Views:
    r: ModalCompareResult = job.result
    tables = [_summary(r)] + _table4(r)
    pred_tables, pred_figs = _prediction(r)
    # the job page lists the input datasets; the rig and its campaign are one click away
    links = [] if r.rig_id is None else [{"href": f"/rigs/{r.rig_id}/campaign", "text": f"campaign of rig {r.rig_id}"}]
    links += [{"href": f"/jobs/{s['job_id']}", "text": f"modal_extract job {s['job_id']}"}
              for c in r.configurations for s in c.sources if "job_id" in s][:12]
    return Views(figures=_trend_figures(r) + pred_figs + _mac_figures(r) + _frf_figures(r), tables=tables + pred_tables,
                 notes=list(r.notes), links=links)
