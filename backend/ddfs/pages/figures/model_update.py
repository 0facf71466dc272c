"""``model_update`` view: fitted against starting parameters with their uncertainty, and every
paired measured mode against the model before and after updating."""

from __future__ import annotations

from ddfs.jobs.kinds.model_update import ModelUpdateResult, PairedMode
from ddfs.pages.figures.spec import Column, Table, ViewJob, Views, axis, colour, figure
from ddfs.science.rig import parameter_schema


def build(job: ViewJob) -> Views:
    r: ModelUpdateResult = job.result
    units = {f["name"]: f["unit"] for f in parameter_schema()}
    params = Table(id="parameters", title="Fitted parameters", columns=[
        Column(key="parameter", label="Parameter"), Column(key="unit", label="Unit"), Column(key="initial", label="Start", digits=5),
        Column(key="fitted", label="Fitted", digits=5), Column(key="change", label="Change", unit="%", digits=3),
        Column(key="stderr", label="Std. error", digits=3), Column(key="per_percent", label="Change per 1 % frequency error", unit="%", digits=3)],
        rows=[{"parameter": n, "unit": units.get(n) or "–", "initial": r.initial.get(n), "fitted": v,
               "change": 100 * (v - r.initial[n]) / r.initial[n] if r.initial.get(n) else None,
               "stderr": r.uncertainty[n].stderr if n in r.uncertainty else None,
               "per_percent": 100 * r.uncertainty[n].relative_per_percent if n in r.uncertainty and r.uncertainty[n].relative_per_percent is not None else None}
              for n, v in r.parameters.items()])
    before = {(m.configuration.label, m.measured_hz): m for m in r.before}
    pairs = Table(id="pairs", title="Measured modes against the model", columns=[
        Column(key="configuration", label="Configuration"), Column(key="measured_hz", label="Measured", unit="Hz", digits=5),
        Column(key="model_name", label="Model mode"), Column(key="before_hz", label="Before", unit="Hz", digits=5),
        Column(key="after_hz", label="After", unit="Hz", digits=5), Column(key="before_error", label="Error before", unit="%", digits=3),
        Column(key="after_error", label="Error after", unit="%", digits=3)],
        rows=[{"configuration": m.configuration.label, "measured_hz": m.measured_hz, "model_name": m.model_name,
               "before_hz": b.model_hz if b else None, "after_hz": m.model_hz,
               "before_error": 100 * b.relative_error if b and b.relative_error is not None else None,
               "after_error": 100 * m.relative_error if m.relative_error is not None else None}
              for m in r.after for b in [before.get((m.configuration.label, m.measured_hz))]])
    measured = [m.measured_hz for m in r.after]
    top = max(measured + [m.model_hz for m in r.after + r.before], default=1.0)
    traces = [{"type": "scatter", "mode": "lines", "name": "model = measured", "x": [0, top], "y": [0, top], "hoverinfo": "skip",
               "line": {"color": colour("neutral"), "dash": "dot", "width": 1}},
              {"type": "scatter", "mode": "markers", "name": "before updating", "x": [m.measured_hz for m in r.before],
               "y": [m.model_hz for m in r.before], "marker": {"color": colour("neutral"), "symbol": "x", "size": 8}},
              {"type": "scatter", "mode": "markers", "name": "after updating", "x": measured, "y": [m.model_hz for m in r.after],
               "marker": {"color": colour("model"), "size": 8}}]
    fig = figure("pairs", "Model against measured frequency", traces, height=420, x=axis("measured frequency", model=PairedMode, field="measured_hz"),
                 y=axis("model frequency", model=PairedMode, field="model_hz"))
    notes = [f"{u.parameter}: {u.reason}" for u in r.unidentifiable]
    notes += [f"An alternative solution with the same cost ({a.cost:.3g}): " + ", ".join(f"{k} = {v:.4g}" for k, v in a.parameters.items())
              for a in r.alternatives]
    notes.append(f"Cost {r.cost:.3g} after {r.n_starts} starts; pairing per configuration: {', '.join(r.pairing)}.")
    return Views(figures=[fig], tables=[params, pairs], notes=notes)
