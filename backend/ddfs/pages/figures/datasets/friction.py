"""Friction records: force against velocity per drive axis, what a friction_fit job fits with
the Stribeck model (eq. 20). Steady-state points are drawn as they are. A raw run (a time
column) is drawn as the fit sees it: its constant-velocity plateaus (found as friction_fit finds
them with its default tolerances) as the points, over a light scatter of evenly spaced raw
samples; the force axis spans the plateaus, not the acceleration transients (a few % of the
samples at +-1,000 N would hide ~30 N of friction). A run stored with position instead of
velocity is a time record."""

from __future__ import annotations

import numpy as np

from ddfs.jobs.kinds.friction_fit import FrictionFitParams
from ddfs.pages.figures.datasets import time_series
from ddfs.pages.figures.datasets.request import ViewRequest
from ddfs.pages.figures.numbers import significant
from ddfs.pages.figures.spec import Views, axis, colour, figure, packed
from ddfs.science.identification.friction import extract_plateaus
from ddfs.services.dataset_data import DatasetData

SCATTER_POINTS = 8000
AXIS_COLOURS = {1: "measured", 2: "axis_y2"}
#: Margin around the plateaus' force span, as a fraction of it, when the axis is set to them.
FORCE_MARGIN = 0.25


def _points(data: DatasetData, has_axis: bool) -> tuple[list[dict], str]:
    # velocity and axis at exactly the samples kept for force: every point is a true sample
    idx, values = data.paired("force", ["velocity", *(["axis"] if has_axis else [])], SCATTER_POINTS)
    axes = values["axis"] if has_axis else np.ones(idx.size)
    traces = []
    for a in (1, 2):
        mask = axes == a
        if mask.any():
            traces.append({"type": "scatter", "mode": "markers", "name": f"measured, axis y{a}" if has_axis else "measured",
                           "x": packed(values["velocity"][mask]), "y": packed(values["force"][mask]),
                           "marker": {"color": colour(AXIS_COLOURS[a]), "size": 4, "opacity": 0.7}})
    note = (f"{idx.size:,} of {data.n_samples:,} samples (min/max of force per bucket)" if idx.size < data.n_samples else f"{idx.size:,} points")
    return traces, f"{note}. Fit the Stribeck model (eq. 20) with a friction_fit job."


def _raw_run(data: DatasetData, has_axis: bool):
    """Plateau points over a light density of the raw samples, and the force range of the plateaus."""
    names = ["time", "velocity", "force", *(["axis"] if has_axis else [])]
    values = data.raw(names)
    t, v, f = values["time"], values["velocity"], values["force"]
    axes = values["axis"] if has_axis else np.ones(t.size)
    p = FrictionFitParams()
    stride = max(1, t.size // SCATTER_POINTS)
    traces, found, levels = [], [], []
    for a in (1, 2):
        sel = axes == a
        if not sel.any():
            continue
        name = f"axis y{a}" if has_axis else "run"
        traces.append({"type": "scatter", "mode": "markers", "name": f"raw samples, {name}", "x": packed(v[sel][::stride]),
                       "y": packed(f[sel][::stride]), "hoverinfo": "skip",
                       "marker": {"color": colour(AXIS_COLOURS[a]), "size": 3, "opacity": 0.12}})
        try:
            pl = extract_plateaus(t[sel], v[sel], f[sel], rel_tolerance=p.plateau_rel_tolerance,
                                  force_rel_tolerance=p.plateau_force_rel_tolerance, min_samples=p.plateau_min_samples)
        except ValueError:  # too short or not increasing in time: the samples alone
            continue
        found.append(f"{pl.velocity.size} on {name}")
        levels.extend(pl.force.tolist())
        traces.append({"type": "scatter", "mode": "markers", "name": f"plateaus the fit uses, {name}", "x": packed(pl.velocity),
                       "y": packed(pl.force), "error_y": {"type": "data", "array": pl.force_std.tolist(), "visible": True, "thickness": 1},
                       "customdata": pl.n_samples.tolist(),
                       "hovertemplate": "%{x:.4g} m/s: %{y:.4g} N (mean of %{customdata} samples)<extra>plateau</extra>",
                       "marker": {"color": colour(AXIS_COLOURS[a]), "size": 9, "line": {"width": 1, "color": "#222"}}})
    span = None
    if levels:
        lo, hi = min(levels), max(levels)
        pad = FORCE_MARGIN * max(hi - lo, abs(hi), abs(lo), 1e-9)
        span = [lo - pad, hi + pad]
    shown = f"one sample in {stride} of {t.size:,}" if stride > 1 else f"all {t.size:,} samples"
    note = (f"Plateaus (constant-velocity segments, mean force ± its standard deviation; friction_fit's default tolerances): "
            f"{', '.join(found) or 'none found'}. Light points: {shown}, transients included"
            + (f"; the force axis spans the plateaus ({significant(span[0])} to {significant(span[1])} N): "
               "double-click the plot to see every sample." if span else "."))
    return traces, note, span


def build(data: DatasetData, request: ViewRequest) -> Views:
    if not {"velocity", "force"} <= set(data.channels):
        return time_series.build(data, request)
    if not request.wants("friction"):
        return Views()
    has_axis = "axis" in data.channels
    span = None
    if "time" in data.channels:
        traces, note, span = _raw_run(data, has_axis)
    else:
        traces, note = _points(data, has_axis)
    y = axis("force", data.channels["force"].unit, **({"range": span} if span else {}))
    fig = figure("friction", "Friction force against velocity", traces, height=480,
                 x=axis("velocity", data.channels["velocity"].unit), y=y, note=note)
    return Views(figures=[fig])
