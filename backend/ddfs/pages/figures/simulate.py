"""``simulate`` view: tracking and synchronous errors and the pitch of one closed-loop run, and its metrics."""

from __future__ import annotations

from ddfs.jobs.kinds._simulation import Metrics, Series
from ddfs.jobs.kinds.simulate import SimulateResult
from ddfs.pages.figures.numbers import significant
from ddfs.pages.figures.spec import Column, Link, Table, ViewJob, Views, axis, colour, figure
from ddfs.jobs.results import unit_of

LINES = (("tracking_y1", "tracking y1", "measured"), ("tracking_y2", "tracking y2", "axis_y2"), ("sync", "synchronous y2 - y1", "model"))


def error_figures(s: Series, id_prefix: str, title: str) -> list:
    """Errors against time (m) and pitch against time (rad) of one run."""
    traces = [{"type": "scatter", "mode": "lines", "name": label, "x": s.time, "y": getattr(s, key),
               "line": {"color": colour(meaning), "width": 1.2}} for key, label, meaning in LINES]
    errors = figure(f"{id_prefix}errors", f"Tracking and synchronous errors{title}", traces,
                    x=axis("time", model=Series), y=axis("error", model=Series, field="sync"), height=380)
    pitch = figure(f"{id_prefix}pitch", f"Pitch error theta_gx{title}",
                   [{"type": "scatter", "mode": "lines", "name": "theta_gx", "x": s.time, "y": s.theta_gx,
                     "line": {"color": colour("model2"), "width": 1.2}}],
                   x=axis("time", model=Series), y=axis("theta_gx", model=Series), height=300)
    return [errors, pitch]


def metrics_table(m: Metrics, table_id: str = "metrics", title: str = "Errors of the run") -> Table:
    rows = [{"quantity": name, "value": getattr(m, name), "unit": unit_of(Metrics, name)} for name in Metrics.model_fields]
    return Table(id=table_id, title=title, rows=rows, columns=[
        Column(key="quantity", label="Quantity"), Column(key="value", label="Value", digits=4), Column(key="unit", label="Unit")],
        note="Tracking: grating scale minus reference per axis; synchronous: y2 - y1; avg is the mean absolute value.")


def build(job: ViewJob) -> Views:
    r: SimulateResult = job.result
    where = f" ({r.controller}, {r.model} model, X_g = {significant(r.X_g)} m, Z_g = {significant(r.Z_g)} m)"
    setup = Table(id="setup", title="Run", columns=[Column(key="item", label="Item"), Column(key="value", label="Value")], rows=[
        {"item": "controller", "value": r.controller}, {"item": "plant model", "value": r.model},
        {"item": "gains", "value": ", ".join(f"{k} = {significant(v)}" for k, v in r.gains.items())},
        {"item": "spectral radius of the linearised loop", "value": significant(r.spectral_radius, 6)},
        {"item": "duration (s) / control period (s)", "value": f"{significant(r.duration_s)} / {significant(r.dt_s, 3)}"},
        {"item": "plant overrides", "value": str(r.plant_overrides or "none")},
        {"item": "design overrides", "value": str(r.design_overrides or "none")}])
    links = [Link(href=f"/datasets/{i}", text="The full time series (sync_error dataset)") for i in job.output_dataset_ids]
    return Views(figures=error_figures(r.series, "", where), tables=[metrics_table(r.metrics), setup], links=links)
