"""``model_update`` view: measured frequencies against the model before and after updating, one
panel per centre-of-gravity configuration (named by its Z_g and X_g), the parameters before ->
after with their change and how well the frequencies determine them, and the button that applies
the fit as a new rig revision (``POST /api/v1/jobs/{id}/apply``).

Modes are counted from 1, as on every other page: "mode 2" of a configuration is its second
measured frequency; the model mode it was paired with is named with its own number.
"""

from __future__ import annotations

import math

from ddfs.jobs.kinds.model_update import ModelUpdateResult, PairedMode
from ddfs.pages.figures.numbers import cell, percent, significant, uncertain
from ddfs.pages.figures.spec import Action, Column, Figure, Link, Table, ViewJob, Views, axis, colour, figure
from ddfs.pages.figures.units import PERCENT
from ddfs.science.rig import parameter_schema

PANEL_COLUMNS = 3
PANEL_HEIGHT_PX = 270
# Plotly's paper-coordinate gaps between panels (fractions of the figure).
GAP_X, GAP_Y = 0.06, 0.1

SERIES = (  # (key, trace name, colour meaning, marker symbol)
    ("measured", "measured", "measured", "circle"),
    ("before", "model before updating", "neutral", "x"),
    ("after", "model after updating", "model", "diamond"),
)


def configuration_label(Z_g: float | None, X_g: float | None) -> str:
    """``"Z_g = 150 mm, X_g = 200 mm"`` (the rig's value when a target gave none)."""
    def mm(v: float | None) -> str:
        return "rig's value" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{significant(1000 * v, 4)} mm"
    return f"Z_g = {mm(Z_g)}, X_g = {mm(X_g)}"


def _key(m: PairedMode) -> tuple:
    return (m.configuration.label, m.configuration.Z_g, m.configuration.X_g)


def _configurations(r: ModelUpdateResult) -> list[tuple[tuple, str, list[tuple[int, PairedMode, PairedMode | None]]]]:
    """Per configuration (in the order of the result): its key, its label and its modes as
    (1-based number among its measured frequencies, after, before)."""
    before = {(_key(m), m.measured_hz): m for m in r.before}
    out: dict[tuple, list] = {}
    for m in r.after:
        out.setdefault(_key(m), []).append(m)
    groups = []
    for key, modes in out.items():
        modes = sorted(modes, key=lambda m: m.measured_hz)
        c = modes[0].configuration
        groups.append((key, configuration_label(c.Z_g, c.X_g), [(k + 1, m, before.get((key, m.measured_hz))) for k, m in enumerate(modes)]))
    return groups


def _model_mode(m: PairedMode) -> str:
    """``"3: high-order torsion"`` (counted from 1; results stored before the model mode's index
    was kept show the name alone)."""
    return m.model_name if m.model_mode is None else f"{m.model_mode + 1}: {m.model_name}"


def _signed_error(model_hz: float | None, measured_hz: float) -> float | None:
    return None if model_hz is None or measured_hz == 0 else (model_hz - measured_hz) / measured_hz


def pairs_table(r: ModelUpdateResult) -> Table:
    rows = []
    for _, label, modes in _configurations(r):
        for number, after, before in modes:
            rows.append({
                "configuration": label, "mode": number, "measured_hz": cell(after.measured_hz),
                "before_mode": None if before is None else _model_mode(before),
                "before_hz": None if before is None else cell(before.model_hz),
                "before_error": percent(None if before is None else _signed_error(before.model_hz, before.measured_hz)),
                "after_mode": _model_mode(after), "after_hz": cell(after.model_hz),
                "after_error": percent(_signed_error(after.model_hz, after.measured_hz))})
    return Table(id="pairs", title="Measured modes against the model, per configuration", rows=rows, collapsed=True, columns=[
        Column(key="configuration", label="Configuration"), Column(key="mode", label="Measured mode"),
        Column(key="measured_hz", label="Measured", unit="Hz"),
        Column(key="before_mode", label="Model mode before"), Column(key="before_hz", label="Model before", unit="Hz"),
        Column(key="before_error", label="Error before", unit="%"),
        Column(key="after_mode", label="Model mode after"), Column(key="after_hz", label="Model after", unit="Hz"),
        Column(key="after_error", label="Error after", unit="%")],
        note="Errors are (model - measured) / measured. Modes are numbered from 1: the measured ones in order of "
             "frequency within their configuration, the model's in order of frequency of the model.")


def _determination(r: ModelUpdateResult, name: str) -> str:
    """How well the frequencies determine ``name``: the flags of the result, in words."""
    for u in r.unidentifiable:
        if u.parameter == name:
            return f"not determined: {u.reason}"
    for w in r.weakly_determined:
        if w.parameter == name:
            return f"weakly determined: {percent(w.relative_per_percent, digits=2)['text']} % per 1 % frequency error"
    if name in r.ties.values():
        tied = ", ".join(sorted(k for k, v in r.ties.items() if v == name))
        return f"determined; {tied} set equal to it"
    u = r.uncertainty.get(name)
    if u is not None and u.relative_per_percent is not None:
        return f"determined: {percent(u.relative_per_percent, digits=2)['text']} % per 1 % frequency error"
    return "determined"


def parameters_table(r: ModelUpdateResult) -> Table:
    units = {f["name"]: f["unit"] for f in parameter_schema()}
    rows = []
    for name, fitted in r.parameters.items():
        start = r.initial.get(name)
        u = r.uncertainty.get(name)
        stderr = u.stderr if u is not None else None
        change = None if not start else PERCENT((fitted - start) / start)
        rows.append({"parameter": name, "unit": units.get(name, "") or "–", "before": cell(start),
                     "after": cell(fitted, uncertain(fitted, stderr)), "change": None if change is None else cell(change, significant(change, 3)),
                     "determined": _determination(r, name)})
    return Table(id="parameters", title="Parameters before -> after updating", rows=rows, columns=[
        Column(key="parameter", label="Parameter"), Column(key="unit", label="Unit"),
        Column(key="before", label="Before (the rig's revision)"), Column(key="after", label="After (± std. error)"),
        Column(key="change", label="Change", unit=PERCENT.unit), Column(key="determined", label="Determined by the frequencies?")],
        note="Values in the unit of their row (SI). A parameter the frequencies do not determine keeps whatever value the "
             "optimiser left it at; do not read it as measured.")


def _panel_axes(k: int, n: int) -> tuple[dict, dict, float, float]:
    """Domains of panel ``k`` of ``n`` (row-major, top row first) and its title's position."""
    cols = min(PANEL_COLUMNS, n)
    rows = math.ceil(n / cols)
    row, col = divmod(k, cols)
    x0, x1 = col / cols + (GAP_X / 2 if col else 0), (col + 1) / cols - (GAP_X / 2 if col < cols - 1 else 0)
    top = 1 - row / rows
    y1, y0 = top - (GAP_Y / 2 if row else 0), top - 1 / rows + (GAP_Y / 2 if row < rows - 1 else 0)
    return {"domain": [x0, x1]}, {"domain": [y0, y1]}, (x0 + x1) / 2, y1


def per_configuration_figure(r: ModelUpdateResult) -> Figure:
    """One panel per configuration: frequency against measured mode number, measured and the
    paired model mode before and after updating (hover: the model mode and the error)."""
    groups = _configurations(r)
    n = max(len(groups), 1)
    traces, annotations, layout = [], [], {}
    for k, (_, label, modes) in enumerate(groups):
        suffix = "" if k == 0 else str(k + 1)
        x_ax, y_ax, title_x, title_y = _panel_axes(k, n)
        numbers = [number for number, _, _ in modes]
        layout[f"xaxis{suffix}"] = {**axis("measured mode", ""), **x_ax, "anchor": f"y{suffix}", "tickmode": "array",
                                    "tickvals": numbers, "range": [0.5, max(numbers) + 0.5]}
        layout[f"yaxis{suffix}"] = {**axis("frequency", "Hz"), **y_ax, "anchor": f"x{suffix}", "rangemode": "tozero"}
        annotations.append({"text": label, "x": title_x, "y": title_y, "xref": "paper", "yref": "paper", "xanchor": "center",
                            "yanchor": "bottom", "showarrow": False, "font": {"size": 12}})
        for key, name, meaning, symbol in SERIES:
            pts = [(number, after if key != "before" else before) for number, after, before in modes]
            pts = [(number, m) for number, m in pts if m is not None]
            y = [m.measured_hz if key == "measured" else m.model_hz for _, m in pts]
            hover = [f"measured mode {number}: {significant(m.measured_hz)} Hz" if key == "measured" else
                     f"model mode {_model_mode(m)}: {significant(m.model_hz)} Hz, "
                     f"error {significant(PERCENT(_signed_error(m.model_hz, m.measured_hz)), 3)} %" for number, m in pts]
            traces.append({"type": "scatter", "mode": "markers", "name": name, "legendgroup": key, "showlegend": k == 0,
                           "x": [number for number, _ in pts], "y": y, "text": hover, "hovertemplate": "%{text}<extra>" + label + "</extra>",
                           "xaxis": f"x{suffix}", "yaxis": f"y{suffix}",
                           "marker": {"color": colour(meaning), "symbol": symbol, "size": 10 if key == "measured" else 9,
                                      "line": {"width": 1.5, "color": colour(meaning)}, **({"opacity": 0.85} if key != "measured" else {})}})
    rows = math.ceil(n / min(PANEL_COLUMNS, n))
    layout.update(annotations=annotations, legend={"orientation": "h", "x": 0, "y": 1 + 0.5 / (rows * 4), "yanchor": "bottom"},
                  margin={"l": 70, "r": 20, "t": 70, "b": 50})
    x0 = layout.pop("xaxis", axis("measured mode", ""))
    y0 = layout.pop("yaxis", axis("frequency", "Hz"))
    return figure("per-configuration", "Measured and model frequencies per configuration", traces, height=120 + rows * PANEL_HEIGHT_PX,
                  x=x0, y=y0, note="Each panel is one centre-of-gravity configuration; hover a point for the model mode and its error.",
                  **layout)


def overall_figure(r: ModelUpdateResult) -> Figure:
    """Every pair in one plot, model against measured, with the line model = measured."""
    top = max([m.measured_hz for m in r.after] + [m.model_hz for m in r.after + r.before], default=1.0)
    traces = [{"type": "scatter", "mode": "lines", "name": "model = measured", "x": [0, top], "y": [0, top], "hoverinfo": "skip",
               "line": {"color": colour("neutral"), "dash": "dot", "width": 1}}]
    for key, name, meaning, symbol in SERIES[1:]:
        pairs = r.before if key == "before" else r.after
        traces.append({"type": "scatter", "mode": "markers", "name": name, "x": [m.measured_hz for m in pairs], "y": [m.model_hz for m in pairs],
                       "text": [configuration_label(m.configuration.Z_g, m.configuration.X_g) for m in pairs],
                       "hovertemplate": "%{text}<br>measured %{x:.1f} Hz, model %{y:.1f} Hz<extra></extra>",
                       "marker": {"color": colour(meaning), "symbol": symbol, "size": 8}})
    return figure("pairs", "Model against measured frequency, all configurations", traces, height=420,
                  x=axis("measured frequency", model=PairedMode, field="measured_hz"), y=axis("model frequency", model=PairedMode, field="model_hz"))


def _worst(modes: list[PairedMode]) -> float | None:
    errors = [abs(m.relative_error) for m in modes if m.relative_error is not None]
    return max(errors) if errors else None


def build(job: ViewJob) -> Views:
    r: ModelUpdateResult = job.result
    notes = []
    before, after = _worst(r.before), _worst(r.after)
    if before is not None and after is not None:
        notes.append(f"Largest frequency error {significant(PERCENT(before), 3)} % before updating, {significant(PERCENT(after), 3)} % after "
                     f"(cost {significant(r.cost, 3)} after {r.n_starts} starts).")
        if after > before:
            notes.append("The updated model misses some measured mode by more than the starting model did: check the pairing "
                         "(table below) and the parameters the frequencies do not determine before applying it.")
    notes += [f"An alternative solution with about the same cost ({significant(a.cost, 3)}): "
              + ", ".join(f"{k} = {significant(v)}" for k, v in a.parameters.items()) for a in r.alternatives]
    methods = sorted(set(r.pairing))
    notes.append(f"Measured modes paired with model modes by {', '.join(methods)} (per configuration).")
    actions = []
    if job.rig_id is not None:
        actions.append(Action(
            id="apply", label="Apply as new rig revision", href=f"/api/v1/jobs/{job.id}/apply",
            description=f"Writes the fitted parameters as a new revision of rig {job.rig_id}; the revision this job started from stays as it was.",
            done=Link(href=f"/rigs/{job.rig_id}#revisions", text=f"Applied: rig {job.rig_id}, revision {{revision}}")))
    return Views(figures=[per_configuration_figure(r), overall_figure(r)], tables=[parameters_table(r), pairs_table(r)],
                 notes=notes, actions=actions)
