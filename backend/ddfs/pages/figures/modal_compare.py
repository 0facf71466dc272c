"""``modal_compare`` views. First what an engineer came to see: the model's natural frequencies
against Z_g, one group per X_g, with the measured modes on them (the configurations a model
update was fitted on told apart from the held-out ones), and the error of every mode at every
configuration as a map. Then the numbers: Table 4's layout per model case, the error of
held-out predictions; and folded under them the detail: the trends along each axis (both models,
revisions toggled in the legend), a MAC matrix per configuration, and the FRF overlays
(measured against each model at the same configuration and points, modes marked)."""

from __future__ import annotations

import numpy as np

from ddfs.jobs.kinds.modal_compare import ComparisonRowOut, ModalCompareResult
from ddfs.pages.figures.numbers import percent, scaled, significant
from ddfs.pages.figures.spec import MODEL_TITLE, Column, Figure, Table, ViewJob, Views, axis, colour, drawn, figure
from ddfs.pages.figures.units import MM, PERCENT, decibels, phase_deg
from ddfs.pages.theme import MODEL_MEANING

_DASHES = ("solid", "dash", "dot", "dashdot", "longdash")
_SYMBOLS = ("circle", "square", "diamond", "triangle-up", "pentagon", "hexagon")
#: Two coordinates closer than this (m) are one configuration: a thousandth of a millimetre.
SAME_M = 1e-6
#: Folded figure groups of the page (drawn when unfolded).
FOLD_TRENDS = "Trends along Z_g and X_g, every model and revision"
FOLD_MAC = "MAC matrices, one per configuration"
FOLD_FRF = "FRF overlays, measured against the models"


def case_label(model: str, revision) -> str:
    return f"{MODEL_TITLE.get(model, model)}, rev. {revision}"


def _dash(r: ModalCompareResult, revision) -> str:
    revisions = list(dict.fromkeys(c.revision for c in r.cases))
    return _DASHES[revisions.index(revision) % len(_DASHES)] if revision in revisions else "solid"


def _primary(r: ModalCompareResult):
    """The case the lead figures show: the 5-DOF model at the job's revision (the first case)."""
    return next((c for c in r.cases if c.model == "paper"), r.cases[0] if r.cases else None)


def _near(a: float, b: float) -> bool:
    return abs(a - b) < SAME_M


def _fitted_configurations(r: ModalCompareResult) -> list[tuple[float, float]]:
    return [] if r.prediction is None else [(c["Z_g"], c["X_g"]) for c in r.prediction.fit_on]


def _is_fitted(r: ModalCompareResult, z: float, x: float) -> bool | None:
    """True, False (held out) or None (no model update in this job)."""
    if r.prediction is None:
        return None
    return any(_near(z, fz) and _near(x, fx) for fz, fx in _fitted_configurations(r))


def frequency_figure(r: ModalCompareResult) -> Figure | None:
    """Natural frequency against Z_g, one group (dash, marker) per X_g: the primary case's model
    modes tracked along Z_g, and the measured modes of every configuration as markers with their
    uncertainty, filled where a model update was fitted on the configuration, open where it was
    held out."""
    case = _primary(r)
    if case is None:
        return None
    x_values = sorted({c.X_g for c in r.configurations}, key=float)
    traces = []
    for k, x in enumerate(x_values):
        where = f"X_g = {scaled(x, MM)}"
        group = f"X_g={MM(x):.6g}"
        dash, symbol = _DASHES[k % len(_DASHES)], _SYMBOLS[k % len(_SYMBOLS)]
        curves = [t for t in r.trends if t.axis == "Z_g" and t.model == case.model and t.revision == case.revision
                  and _near(t.fixed.get("X_g", float("nan")), x)]
        for j, t in enumerate(curves):
            traces.append({"type": "scatter", "mode": "lines", "name": f"{case_label(case.model, case.revision)}, {where}",
                           "legendgroup": group, "showlegend": j == 0, "x": drawn(MM(np.asarray(t.values_m))), "y": drawn(t.frequency_hz),
                           "line": {"color": colour(MODEL_MEANING.get(case.model, "model")), "dash": dash, "width": 1.6},
                           "hovertemplate": f"{t.name}<br>Z_g %{{x:.0f}} mm: %{{y:.1f}} Hz<extra>model, {where}</extra>"})
        rows = [row for row in r.rows if row.model == case.model and row.revision == case.revision and _near(row.X_g, x)]
        for fitted in (True, False, None):
            sel = [row for row in rows if _is_fitted(r, row.Z_g, row.X_g) is fitted]
            if not sel:
                continue
            label = {True: "measured, fitted on", False: "measured, held out", None: "measured"}[fitted]
            traces.append({"type": "scatter", "mode": "markers", "name": f"{label}, {where}", "legendgroup": group,
                           "x": drawn([MM(row.Z_g) for row in sel]), "y": drawn([row.measured_hz for row in sel]),
                           "text": [f"mode {row.mode} ({row.name or 'unpaired'})" for row in sel],
                           # the frequency's spread over the stable orders of its diagram column
                           "error_y": {"type": "data", "array": drawn([row.measured_std_hz or 0.0 for row in sel]), "visible": True,
                                       "thickness": 1.2, "width": 4, "color": colour("measured")},
                           "marker": {"color": colour("measured"), "size": 9, "symbol": symbol if fitted is not False else f"{symbol}-open",
                                      "line": {"width": 2, "color": colour("measured")}},
                           "hovertemplate": f"%{{text}}<br>Z_g %{{x:.0f}} mm: %{{y:.2f}} Hz<extra>{label}, {where}</extra>"})
    note = ("Lines: the model's modes tracked by MAC along Z_g at each X_g; markers: the measured modes, with the spread of "
            "each frequency over the stable orders of the stabilisation diagram as its error bar. "
            + ("Filled markers: configurations the model update was fitted on; open: held out (predicted). "
               if r.prediction is not None else "")
            + "Click a legend entry to hide or show an X_g group.")
    return figure("frequencies_Z_g", f"Natural frequencies against the centre-of-gravity height Z_g, per X_g "
                  f"({case_label(case.model, case.revision)} against the bench)", traces, height=480,
                  x=axis("centre-of-gravity height Z_g", MM.unit), y=axis("natural frequency", "Hz", rangemode="tozero"),
                  legend={"orientation": "v", "x": 1.02, "y": 1, "groupclick": "togglegroup"}, note=note)


def _configuration_label(r: ModalCompareResult, z: float, x: float) -> str:
    fitted = _is_fitted(r, z, x)
    return f"Z_g {scaled(z, MM)}, X_g {scaled(x, MM)}" + ("" if fitted is None else " (fitted)" if fitted else " (held out)")


def _signed_percent(fraction: float) -> str:
    """``+2.7``, ``-0.26``, ``< 0.01`` (the text in a square of the error map, in %)."""
    text = percent(fraction, digits=2)["text"]
    return f"+{text}" if fraction > 0 and not text.startswith("<") else text


def error_map(r: ModalCompareResult) -> Figure | None:
    """The signed frequency error (model - measured) / measured of every paired mode at every
    configuration, one coloured square each: after updating where the job updated the model
    (held-out configurations marked), else the primary case's."""
    case = _primary(r)
    updated = r.prediction is not None
    rows = [x for x in (r.prediction.rows if updated else r.rows)
            if x.model_hz is not None and (updated or (x.model == case.model and x.revision == case.revision))]
    if not rows:
        return None
    configs = sorted({(x.Z_g, x.X_g) for x in rows}, key=lambda c: (c[1], c[0]))
    labels = {c: _configuration_label(r, *c) for c in configs}
    fractions = [(x.model_hz - x.measured_hz) / x.measured_hz for x in rows]
    errors = PERCENT(fractions)
    top = max(abs(e) for e in errors) or 1.0
    trace = {"type": "scatter", "mode": "markers+text", "showlegend": False, "name": "error",
             "x": [f"mode {x.mode}" for x in rows], "y": [labels[(x.Z_g, x.X_g)] for x in rows],
             "text": [_signed_percent(f) for f in fractions], "textfont": {"size": 10},
             "customdata": [[x.name or "", x.measured_hz, x.model_hz] for x in rows],
             "hovertemplate": "%{y}, %{x} (%{customdata[0]}): measured %{customdata[1]:.2f} Hz, model %{customdata[2]:.2f} Hz, "
                              "error %{marker.color:.2f} %<extra></extra>",
             # Plotly's "RdBu" runs from blue (low) to red (high)
             "marker": {"symbol": "square", "size": 34, "color": drawn(errors), "cmin": -top, "cmax": top, "colorscale": "RdBu",
                        "showscale": True, "colorbar": {"title": {"text": "error (%)"}}}}
    modes = sorted({x.mode for x in rows})
    what = "the updated model" if updated else case_label(case.model, case.revision)
    return figure("error_map", f"Frequency error of {what} at every configuration and mode", [trace],
                  height=max(260, 90 + 40 * len(configs)), width=min(1100, 380 + 110 * len(modes)),
                  x=axis("measured mode", None, type="category", categoryorder="array", categoryarray=[f"mode {m}" for m in modes]),
                  y=axis("configuration", None, type="category", categoryorder="array", categoryarray=[labels[c] for c in configs],
                         autorange="reversed"),
                  note="Signed error (model - measured) / measured in %; red: the model is high, blue: low."
                       + (" Held-out configurations are predictions of a model fitted on the others." if updated else ""))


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
                "x": drawn(MM(np.asarray(t.values_m))), "y": drawn(t.frequency_hz),
                "line": {"color": colour(MODEL_MEANING.get(t.model, "model")), "dash": _dash(r, t.revision), "width": 1.8},
                "hovertemplate": f"{t.name}<br>{ax} %{{x:.1f}} mm: %{{y:.2f}} Hz<extra>{group}</extra>"})
            seen.add(group)
        # measured markers: every measured mode at this fixed coordinate (from one case's pairing)
        pts = [p for p in r.pairings if first_paper and p.model == first_paper.model and p.revision == first_paper.revision
               and abs(getattr(p, other) - value) < 1e-9]
        xs = [MM(getattr(p, ax)) for p in pts for f in p.measured_hz if f > 0]
        ys = [f for p in pts for f in p.measured_hz if f > 0]
        traces.append({"type": "scatter", "mode": "markers", "name": "measured", "x": drawn(xs), "y": drawn(ys),
                       "marker": {"color": colour("measured"), "size": 9, "symbol": "circle"},
                       "hovertemplate": f"{ax} %{{x:.1f}} mm: %{{y:.2f}} Hz<extra>measured</extra>"})
        what = "height Z_g" if ax == "Z_g" else "offset X_g"
        figures.append(figure(f"trend_{ax}_{other}_{MM(value):.0f}", f"Natural frequencies against the centre-of-gravity {what} "
                              f"({other} = {scaled(value, MM)})", traces,
                              x=axis(f"centre-of-gravity {ax}", MM.unit), y=axis("natural frequency", "Hz"), fold=FOLD_TRENDS,
                              note="Lines: model modes tracked by MAC along the axis; markers: measured modes. "
                                   "Click a legend entry to hide or show a model revision."))
    return figures


def _mode_name(row: ComparisonRowOut) -> str | None:
    """The model mode's name, or why the measured mode is unpaired."""
    if row.model_hz is not None:
        return row.name
    return f"unpaired: {row.unpaired_reason}" if row.unpaired_reason else "unpaired"


def _table4(r: ModalCompareResult) -> list[Table]:
    tables = []
    floors = sorted({p.mac_floor for p in r.pairings if p.mac_floor is not None})
    floor = (f" Paired by MAC where shapes exist, only at a MAC of {significant(floors[0])} or more: a measured mode below it "
             "is unpaired, with the reason." if len(floors) == 1 else "")
    for case in r.cases:
        rows = [x for x in r.rows if x.model == case.model and x.revision == case.revision]
        tables.append(Table(id=f"table4_{case.model}_{case.revision}", title=f"Table 4 layout: {case_label(case.model, case.revision)}",
                            columns=[Column(key="Z_g_mm", label="Z_g", unit=MM.unit, digits=4), Column(key="X_g_mm", label="X_g", unit=MM.unit, digits=4),
                                     Column(key="mode", label="Mode"), Column(key="name", label="Mode of vibration (model)"),
                                     Column(key="model_hz", label="Prediction natural frequency", unit="Hz", digits=5),
                                     Column(key="measured_hz", label="Experiment natural frequency", unit="Hz", digits=5),
                                     Column(key="error_percent", label="Relative error", unit=PERCENT.unit, digits=3),
                                     Column(key="mac", label="MAC", unit="", digits=3)],
                            rows=[{"Z_g_mm": MM(x.Z_g), "X_g_mm": MM(x.X_g), "mode": x.mode, "name": _mode_name(x), "model_hz": x.model_hz,
                                   "measured_hz": x.measured_hz,
                                   "error_percent": PERCENT(x.relative_error), "mac": x.mac}
                                  for x in rows],
                            note="Relative error = |model - measured| / measured, as in the paper's Table 4." + floor))
    return tables


def _summary(r: ModalCompareResult) -> Table:
    return Table(id="summary", title="Error per model and revision", columns=[
        Column(key="case", label="Model"), Column(key="n", label="Paired modes"),
        Column(key="max", label="Max error", unit=PERCENT.unit, digits=3), Column(key="mean", label="Mean error", unit=PERCENT.unit, digits=3),
        Column(key="unpaired", label="Unpaired measured modes")],
        rows=[{"case": case_label(s.model, s.revision), "n": s.n, "max": PERCENT(s.max_error),
               "mean": PERCENT(s.mean_error), "unpaired": s.unpaired} for s in r.summary])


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
        out.append(figure(f"mac_{MM(p.Z_g):.0f}_{MM(p.X_g):.0f}",
                          f"MAC, measured against {case_label(case.model, case.revision)} at Z_g = {scaled(p.Z_g, MM)}, X_g = {scaled(p.X_g, MM)}",
                          traces, height=320, x=axis("model mode", None, type="category"), y=axis("measured mode", None, type="category"),
                          fold=FOLD_MAC))
    return out


def _prediction(r: ModalCompareResult) -> tuple[list[Table], list[Figure]]:
    pred = r.prediction
    if pred is None:
        return [], []
    fit_on = ", ".join(f"(Z_g {scaled(c['Z_g'], MM)}, X_g {scaled(c['X_g'], MM)})" for c in pred.fit_on)
    summary = Table(id="prediction_summary", title="Prediction at configurations the model never saw", columns=[
        Column(key="stage", label="Model"), Column(key="set", label="Configurations"), Column(key="n", label="Modes"),
        Column(key="max", label="Max error", unit=PERCENT.unit, digits=3), Column(key="mean", label="Mean error", unit=PERCENT.unit, digits=3)],
        rows=[{"stage": "updated" if s.stage == "after" else "before updating", "set": "fitted" if s.fitted else "held out",
               "n": s.n, "max": PERCENT(s.max_error), "mean": PERCENT(s.mean_error)}
              for s in sorted(pred.summary, key=lambda s: (s.stage != "before", not s.fitted))],
        note=(f"Updated on {fit_on}; the held-out rows are predictions." if any(not s.fitted for s in pred.summary) else
              f"Updated on every measured configuration ({fit_on}): none is held out, so every row is the fit's "
              "residual, not a prediction."))
    params = Table(id="prediction_parameters", title="Updated parameters", columns=[
        Column(key="parameter", label="Parameter"), Column(key="initial", label="Start", digits=5),
        Column(key="fitted", label="Updated", digits=5), Column(key="change", label="Change", unit=PERCENT.unit, digits=3)],
        rows=[{"parameter": n, "initial": pred.initial.get(n), "fitted": v,
               "change": PERCENT((v - pred.initial[n]) / pred.initial[n]) if pred.initial.get(n) else None} for n, v in pred.parameters.items()])
    every = Table(id="prediction_rows", title="The updated model at every configuration", columns=[
        Column(key="Z_g_mm", label="Z_g", unit=MM.unit, digits=4), Column(key="X_g_mm", label="X_g", unit=MM.unit, digits=4),
        Column(key="set", label="Configuration"), Column(key="mode", label="Mode"), Column(key="name", label="Mode of vibration (model)"),
        Column(key="measured_hz", label="Measured", unit="Hz", digits=5), Column(key="before_hz", label="Before updating", unit="Hz", digits=5),
        Column(key="model_hz", label="Updated", unit="Hz", digits=5), Column(key="error_percent", label="Error after", unit=PERCENT.unit, digits=3)],
        rows=[{"Z_g_mm": MM(x.Z_g), "X_g_mm": MM(x.X_g), "set": "fitted" if x.fitted else "held out", "mode": x.mode, "name": x.name,
               "measured_hz": x.measured_hz, "before_hz": b.model_hz, "model_hz": x.model_hz,
               "error_percent": PERCENT(x.relative_error)}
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

        def db(h):
            return drawn(decibels(h))

        def phase(h):
            return drawn(phase_deg(h))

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
            f"Z_g = {scaled(ov.Z_g, MM)}, X_g = {scaled(ov.X_g, MM)}", traces, height=560, fold=FOLD_FRF,
            # the frequency axis sits under the lowest plot (coherence): anchored to the
            # magnitude plot, its title was drawn over the phase plot
            x=axis("frequency", "Hz", anchor="y3"), y=axis("|H|", f"dB re 1 {ov.unit}", domain=[0.45, 1.0], anchor="x"), shapes=shapes,
            yaxis2=axis("phase", "deg", domain=[0.2, 0.4], range=[-180, 180], dtick=90, anchor="x"),
            yaxis3=axis("coherence", "", domain=[0.0, 0.13], range=[0, 1.05], anchor="x")))
    return out


def build(job: ViewJob) -> Views:
    r: ModalCompareResult = job.result
    pred_tables, pred_figs = _prediction(r)
    table4 = _table4(r)
    # the primary case's Table 4 shows its summary rows; the other cases' are one click away
    table4 = table4[:1] + [t.model_copy(update={"collapsed": True}) for t in table4[1:]]
    pred_summary = [t for t in pred_tables if t.id == "prediction_summary"]
    pred_detail = [t.model_copy(update={"collapsed": True}) for t in pred_tables if t.id != "prediction_summary"]
    tables = [_summary(r)] + pred_summary + table4 + pred_detail
    lead = [f for f in (frequency_figure(r), error_map(r)) if f is not None]
    pred_figs = [f.model_copy(update={"fold": FOLD_TRENDS}) for f in pred_figs]
    # the job page lists the input datasets; the rig and its campaign are one click away
    links = [] if r.rig_id is None else [{"href": f"/rigs/{r.rig_id}/campaign", "text": f"campaign of rig {r.rig_id}"}]
    links += [{"href": f"/jobs/{s['job_id']}", "text": f"modal_extract job {s['job_id']}"}
              for c in r.configurations for s in c.sources if "job_id" in s][:12]
    return Views(figures=lead + pred_figs + _trend_figures(r) + _mac_figures(r) + _frf_figures(r), tables=tables,
                 notes=list(r.notes), links=links)
