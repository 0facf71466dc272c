"""``friction_fit`` view: eq. 20 fitted per axis drawn over the points the fit used (after
invert_force and plateau extraction), both sides of an asymmetric fit, and the parameter table
with standard errors and 95 % intervals."""

from __future__ import annotations

import numpy as np

from ddfs.jobs.kinds.friction_fit import FrictionFitResult, FrictionPoints, FrictionSide
from ddfs.pages.figures.spec import Column, Table, ViewJob, Views, axis, colour, figure
from ddfs.science.friction_model import PARAMETER_NAMES, StribeckParameters, friction_force

AXIS_CODES = {"y1": 1.0, "y2": 2.0}
POINT_COLOUR = {"y1": "measured", "y2": "axis_y2"}
CURVE_COLOUR = {"y1": "model", "y2": "model2"}
# Curve samples per side: linear in |v| plus geometric towards rest, so the Stribeck hump
# (v ~ v_s, often a hundredth of the top speed) is resolved.
CURVE_POINTS = 200


def _speeds(v_max: float) -> np.ndarray:
    return np.unique(np.concatenate([np.linspace(0.0, v_max, CURVE_POINTS)[1:], np.geomspace(v_max * 1e-4, v_max, CURVE_POINTS)]))


def _parameters(side: FrictionSide) -> StribeckParameters:
    return StribeckParameters(**{k: getattr(side, k) for k in PARAMETER_NAMES})


def _sides(name: str, fit) -> list[tuple[str, FrictionSide, int]]:
    """(label, parameter set, sign of the velocities it holds for; 0 for both)."""
    if fit.negative is None:
        return [(name, fit, 0)]
    return [(f"{name} positive", fit, 1), (f"{name} negative", fit.negative, -1)]


def _curves(name: str, fit, v: np.ndarray) -> list[dict]:
    """Eq. 20 (from the science core) over the velocities of the axis's points, one trace per
    parameter set, broken at rest (eq. 20 holds for v != 0)."""
    traces = []
    for label, side, sign in _sides(name, fit):
        x: list[float | None] = []
        y: list[float | None] = []
        for s in ((-1, 1) if sign == 0 else (sign,)):
            reach = float(np.max(s * v)) if np.any(s * v > 0) else 0.0
            if reach <= 0:
                continue
            grid = np.sort(s * _speeds(reach))
            if x:
                x.append(None), y.append(None)
            x += grid.tolist()
            y += friction_force(grid, _parameters(side)).tolist()
        if x:
            traces.append({"type": "scatter", "mode": "lines", "name": f"fitted eq. 20, {label}", "x": x, "y": y,
                           "line": {"color": colour(CURVE_COLOUR[name]), "width": 2.5, "dash": "dash" if sign < 0 else "solid"}})
    return traces


def _parameter_table(r: FrictionFitResult) -> Table:
    rows = []
    for name, fit in r.axes.items():
        for label, side, _ in _sides(name, fit):
            for p in PARAMETER_NAMES:
                ci = getattr(side.ci95, p)
                rows.append({"axis": label, "parameter": p, "unit": FrictionSide.model_fields[p].json_schema_extra["unit"] or "–",
                             "value": getattr(side, p), "stderr": getattr(side.stderr, p),
                             "lo": ci[0] if ci else None, "hi": ci[1] if ci else None, "fixed": "fixed" if p in side.fixed else ""})
            rows.append({"axis": label, "parameter": "rmse", "unit": "N", "value": side.rmse, "stderr": None, "lo": None, "hi": None,
                         "fixed": f"{side.n_points} points"})
    return Table(id="parameters", title="Fitted Stribeck parameters (eq. 20)", rows=rows, columns=[
        Column(key="axis", label="Axis"), Column(key="parameter", label="Parameter"), Column(key="unit", label="Unit"),
        Column(key="value", label="Value", digits=5), Column(key="stderr", label="Std. error", digits=3),
        Column(key="lo", label="95 % low", digits=5), Column(key="hi", label="95 % high", digits=5), Column(key="fixed", label="Note")])


def build(job: ViewJob) -> Views:
    r: FrictionFitResult = job.result
    axis_code = np.asarray(r.points.axis, dtype=float)
    v_all, f_all = np.asarray(r.points.velocity, dtype=float), np.asarray(r.points.force, dtype=float)
    traces = []
    for name, fit in r.axes.items():
        sel = axis_code == AXIS_CODES[name]
        v, f = v_all[sel], f_all[sel]
        traces.append({"type": "scatter", "mode": "markers", "name": f"points fitted, {name}", "x": v.tolist(), "y": f.tolist(),
                       "marker": {"size": 5, "opacity": 0.6, "color": colour(POINT_COLOUR[name])}})
        traces += _curves(name, fit, v)
    fig = figure("fit", "Friction force against velocity", traces, height=460,
                 x=axis("velocity", model=FrictionPoints), y=axis("friction force", model=FrictionPoints, field="force"),
                 note="The points are the ones the fit used (plateau means of raw runs, sign as after invert_force).")
    notes = list(r.notes) + [f"{label}: {w}" for name, fit in r.axes.items() for label, side, _ in _sides(name, fit) for w in side.warnings]
    return Views(figures=[fig], tables=[_parameter_table(r)], notes=notes)
