"""``friction_fit`` view: eq. 20 fitted per axis drawn over the points the fit used (after
invert_force and plateau extraction), both sides of an asymmetric fit, and the parameter table
with standard errors and 95 % intervals."""

from __future__ import annotations

import numpy as np

from ddfs.jobs.kinds.friction_fit import FrictionFitResult, FrictionPoints, FrictionSide
from ddfs.pages.figures.numbers import cell, interval, significant, uncertain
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
                value, stderr, ci = getattr(side, p), getattr(side.stderr, p), getattr(side.ci95, p)
                fixed = p in side.fixed
                rows.append({"axis": label, "parameter": p, "unit": FrictionSide.model_fields[p].json_schema_extra["unit"] or "–",
                             "value": cell(value, significant(value) if fixed else uncertain(value, stderr)),
                             "ci95": interval(*ci, uncertainty=stderr) if ci else "–",
                             "note": "fixed" if fixed else _flag(p, side)})
            rows.append({"axis": label, "parameter": "rmse", "unit": "N", "value": cell(side.rmse, significant(side.rmse, 3)), "ci95": "–",
                         "note": f"{side.n_points} points, |v| {significant(side.speed_range[0], 3)} to {significant(side.speed_range[1], 3)} m/s"})
    return Table(id="parameters", title="Fitted Stribeck parameters (eq. 20)", rows=rows, columns=[
        Column(key="axis", label="Axis"), Column(key="parameter", label="Parameter"), Column(key="unit", label="Unit"),
        Column(key="value", label="Value ± std. error"), Column(key="ci95", label="95 % interval"), Column(key="note", label="Note")],
        note="Values rounded to their standard error, in the unit of their row.")


def _flag(p: str, side: FrictionSide) -> str:
    """'not determined' when a warning of the fit names the parameter."""
    return "not determined (see the warning above)" if any(w.startswith(f"{p} ") for w in side.warnings) else ""


def _y_range(traces: list[dict]) -> list[float]:
    """A force range that shows the friction: the fitted curves and the bulk of the points
    (a few outlying samples do not squash the curve into a line)."""
    curves = [abs(y) for t in traces if t["mode"] == "lines" for y in t["y"] if y is not None]
    points = np.abs(np.concatenate([np.asarray(t["y"], dtype=float) for t in traces if t["mode"] == "markers"] or [np.zeros(1)]))
    top = max(max(curves, default=0.0), float(np.percentile(points, 99)) if points.size else 0.0, 1e-9)
    return [-1.12 * top, 1.12 * top] if any(y < 0 for t in traces for y in t["y"] if y is not None) else [0.0, 1.12 * top]


def _speed_figure(r: FrictionFitResult, axis_code: np.ndarray, v_all: np.ndarray, f_all: np.ndarray):
    """|friction| against |v| on a logarithmic speed axis, one curve per parameter set: the
    Stribeck dip near v_s (a hundredth of the top speed) is visible there."""
    traces = []
    for name, fit in r.axes.items():
        sel = axis_code == AXIS_CODES[name]
        v, f = v_all[sel], f_all[sel]
        for label, side, sign in _sides(name, fit):
            on = v * sign > 0 if sign else v != 0
            if not np.any(on):
                continue
            speed = np.abs(v[on])
            traces.append({"type": "scatter", "mode": "markers", "name": f"points fitted, {label}", "x": speed.tolist(),
                           "y": np.abs(f[on]).tolist(), "marker": {"size": 7, "color": colour(POINT_COLOUR[name]),
                                                                   "symbol": "circle" if sign >= 0 else "circle-open"}})
            grid = np.geomspace(float(speed.min()) * 0.5, float(speed.max()) * 1.05, CURVE_POINTS)
            traces.append({"type": "scatter", "mode": "lines", "name": f"fitted eq. 20, {label}", "x": grid.tolist(),
                           "y": np.abs(friction_force(grid if sign >= 0 else -grid, _parameters(side))).tolist(),
                           "line": {"color": colour(CURVE_COLOUR[name]), "width": 2.5, "dash": "dash" if sign < 0 else "solid"}})
    return figure("stribeck", "Friction magnitude against speed (logarithmic speed)", traces, height=420,
                  x=axis("speed |v|", model=FrictionPoints, field="velocity", type="log"),
                  y=axis("friction force |F|", model=FrictionPoints, field="force", range=_y_range(traces)),
                  note="Each direction of motion on its own (hollow points: negative velocity); the Stribeck dip sits near v_s.")


def build(job: ViewJob) -> Views:
    r: FrictionFitResult = job.result
    axis_code = np.asarray(r.points.axis, dtype=float)
    v_all, f_all = np.asarray(r.points.velocity, dtype=float), np.asarray(r.points.force, dtype=float)
    traces = []
    for name, fit in r.axes.items():
        sel = axis_code == AXIS_CODES[name]
        v, f = v_all[sel], f_all[sel]
        traces.append({"type": "scatter", "mode": "markers", "name": f"points fitted, {name}", "x": v.tolist(), "y": f.tolist(),
                       "marker": {"size": 7, "opacity": 0.8, "color": colour(POINT_COLOUR[name])}})
        traces += _curves(name, fit, v)
    fig = figure("fit", "Friction force against velocity", traces, height=460,
                 x=axis("velocity", model=FrictionPoints), y=axis("friction force", model=FrictionPoints, field="force", range=_y_range(traces)),
                 note="The points are the ones the fit used (plateau means of raw runs, sign as after invert_force).")
    notes = list(r.notes) + [f"{label}: {w}" for name, fit in r.axes.items() for label, side, _ in _sides(name, fit) for w in side.warnings]
    return Views(figures=[fig, _speed_figure(r, axis_code, v_all, f_all)], tables=[_parameter_table(r)], notes=notes)
