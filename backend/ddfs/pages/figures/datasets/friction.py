"""Friction records: force against velocity per drive axis (the points a friction_fit job fits
with the Stribeck model, eq. 20). A run stored with position instead of velocity is a time record."""

from __future__ import annotations

import numpy as np

from ddfs.pages.figures.datasets import time_series
from ddfs.pages.figures.datasets.request import ViewRequest
from ddfs.pages.figures.spec import Views, axis, colour, figure, packed
from ddfs.services.dataset_data import DatasetData

SCATTER_POINTS = 8000
AXIS_COLOURS = {1: "measured", 2: "axis_y2"}


def build(data: DatasetData, request: ViewRequest) -> Views:
    if not {"velocity", "force"} <= set(data.channels):
        return time_series.build(data, request)
    if not request.wants("friction"):
        return Views()
    has_axis = "axis" in data.channels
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
    fig = figure("friction", "Friction force against velocity", traces, height=480,
                 x=axis("velocity", data.channels["velocity"].unit), y=axis("force", data.channels["force"].unit),
                 note=f"{note}. Fit the Stribeck model (eq. 20) with a friction_fit job.")
    return Views(figures=[fig])
