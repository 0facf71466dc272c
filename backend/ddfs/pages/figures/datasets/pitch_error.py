"""Pitch-error runs: theta_gx (in urad) and the stage position against time, and theta_gx
against the position (a pitch error is a function of where the stage is)."""

from __future__ import annotations

from ddfs.pages.figures.datasets import time_series
from ddfs.pages.figures.datasets.request import ViewRequest
from ddfs.pages.figures.spec import Figure, Views, axis, colour, figure, packed
from ddfs.services.dataset_data import DatasetData

SCATTER_POINTS = 8000


def against_position(data: DatasetData, request: ViewRequest) -> Figure | None:
    if not request.wants("position") or not {"theta_gx", "position"} <= set(data.channels):
        return None
    # position at exactly the samples kept for theta_gx: the pairs are true samples
    idx, values = data.paired("theta_gx", ["position"], SCATTER_POINTS)
    factor, unit = time_series.display_unit(data.channels["theta_gx"].unit, True)
    p_unit = data.channels["position"].unit
    trace = {"type": "scatter", "mode": "markers", "name": "theta_gx", "x": packed(values["position"]),
             "y": packed(values["theta_gx"] * factor), "marker": {"color": colour("measured"), "size": 3},
             "hovertemplate": f"position %{{x:.5g}} {p_unit}: %{{y:.4g}} {unit}<extra></extra>"}
    shown = f"{idx.size:,} of {data.n_samples:,} samples (min/max of theta_gx)" if idx.size < data.n_samples else f"{idx.size:,} samples"
    return figure("position", "Pitch angle against position", [trace], x=axis("position", p_unit), y=axis("theta_gx", unit),
                  height=360, note=shown)


def build(data: DatasetData, request: ViewRequest) -> Views:
    figs = [time_series.figure(data, request, title="Pitch angle and position against time", first=("theta_gx", "position"),
                               micro=("theta_gx",)),
            against_position(data, request)]
    return Views(figures=[f for f in figs if f])
