"""Measured modal tables: natural frequency against mode number (per Z_g/X_g setting when the
table has those columns)."""

from __future__ import annotations

import numpy as np

from ddfs.pages.figures.datasets import time_series
from ddfs.pages.figures.datasets.request import ViewRequest
from ddfs.pages.figures.spec import Views, axis, colour, figure, packed
from ddfs.pages.theme import TRACE_COLOURS
from ddfs.services.dataset_data import DatasetData


def build(data: DatasetData, request: ViewRequest) -> Views:
    if not {"mode", "frequency"} <= set(data.channels):
        return time_series.build(data, request)
    if not request.wants("modes"):
        return Views()
    values = data.raw(["mode", "frequency", *[k for k in ("Z_g", "X_g") if k in data.channels]])
    settings = np.stack([values[k] for k in ("Z_g", "X_g") if k in values], axis=1) if "Z_g" in values or "X_g" in values else None
    groups = np.unique(settings, axis=0) if settings is not None else [None]
    traces = []
    for k, g in enumerate(groups):
        mask = np.all(settings == g, axis=1) if g is not None else np.ones(values["mode"].shape, bool)
        label = ", ".join(f"{key} = {v:g} m" for key, v in zip([k for k in ("Z_g", "X_g") if k in values], g)) if g is not None else "measured"
        traces.append({"type": "scatter", "mode": "markers", "name": label, "x": packed(values["mode"][mask]),
                       "y": packed(values["frequency"][mask]),
                       "marker": {"color": TRACE_COLOURS[k % len(TRACE_COLOURS)] if g is not None else colour("measured"), "size": 8}})
    fig = figure("modes", "Measured natural frequencies", traces, height=400, x=axis("mode", "", dtick=1),
                 y=axis("natural frequency", data.channels["frequency"].unit), note=f"{values['mode'].size} measured modes",
                 showlegend=len(traces) > 1)
    return Views(figures=[fig])
