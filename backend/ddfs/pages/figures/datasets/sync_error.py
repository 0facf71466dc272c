"""Synchronous-error runs: the synchronous error y2 - y1 and the tracking errors y_i - y_i,ref
in µm first (derived on the server from every sample, before decimation; the four positions
drawn alone are four near-identical ramps), the stored channels behind the picker."""

from __future__ import annotations

from ddfs.pages.figures.datasets import time_series
from ddfs.pages.figures.datasets.request import ViewRequest
from ddfs.pages.figures.spec import Views
from ddfs.services.dataset_data import DatasetData


def build(data: DatasetData, request: ViewRequest) -> Views:
    fig = time_series.figure(data, request, title="Synchronous and tracking errors", first=data.derived, micro=data.derived,
                             hint="Synchronous error y2 - y1 and tracking errors y_i - y_i,ref, computed on the server from every sample, in µm.")
    return Views(figures=[fig] if fig else [])
