"""Channels against time (or sample index), one panel each, min/max-decimated to the plot's
width over the visible range: read from the stored overviews for a whole record or a coarse
zoom, from the raw samples for a fine one. The default view of a time-record kind."""

from __future__ import annotations

from typing import Iterable

from ddfs.pages.figures.datasets.request import ViewRequest
from ddfs.pages.figures.spec import Choice, Figure, Refetch, Views, colour, packed, with_unit
from ddfs.services.dataset_data import DatasetData

#: Small SI quantities drawn in micro-units: errors of a few µm read as "3.2 µm", not "3.2e-6 m".
MICRO = {"m": "µm", "rad": "µrad"}
MAX_DEFAULT_CHANNELS = 8
PANEL_HEIGHT, PANEL_GAP = 150, 0.035


def display_unit(unit: str, micro: bool) -> tuple[float, str]:
    """(factor, unit) a channel of SI ``unit`` is drawn in."""
    return (1e6, MICRO[unit]) if micro and unit in MICRO else (1.0, unit)


def figure(data: DatasetData, request: ViewRequest, *, figure_id: str = "time", title: str = "Channels",
           first: Iterable[str] = (), micro: Iterable[str] = (), hint: str = "") -> Figure | None:
    """The panels of ``first`` (shown by default), then the other channels (behind the picker)."""
    if not request.wants(figure_id):
        return None
    micro = set(micro)
    x_name = data.abscissa
    first = [n for n in first if n in data.channels]
    ys = first + [n for n in data.channels if n != x_name and n not in first]
    if not ys:
        return None
    picked = request.picked(figure_id)
    shown = data.check(picked) if picked is not None else (first or ys[:MAX_DEFAULT_CHANNELS])
    start, stop = data.index_range(request.x_min, request.x_max)
    series = data.series(shown, start, stop, request.max_points)
    n = len(shown)
    h = (1 - PANEL_GAP * (n - 1)) / max(n, 1)
    x_unit = data.channels[x_name].unit if x_name else None
    layout: dict = {"height": max(380, 70 + PANEL_HEIGHT * n), "showlegend": False, "hovermode": "x unified",
                    "uirevision": "keep", "margin": {"l": 80, "r": 20, "t": 10, "b": 50},
                    "xaxis": {"title": {"text": with_unit(x_name, x_unit) if x_name else "sample index (–)"},
                              "anchor": f"y{n}" if n > 1 else "y"}}
    if request.x_min is not None and request.x_max is not None:
        layout["xaxis"] |= {"range": [request.x_min, request.x_max], "autorange": False}
    traces = []
    for i, name in enumerate(shown):
        factor, unit = display_unit(data.channels[name].unit, name in micro)
        top = 1 - i * (h + PANEL_GAP)
        key = "yaxis" if i == 0 else f"yaxis{i + 1}"
        layout[key] = {"title": {"text": with_unit(name, unit), "standoff": 4, "font": {"size": 11}},
                       "domain": [max(0.0, top - h), top], "anchor": "x"}
        d = series[name]
        traces.append({"type": "scatter", "mode": "lines", "name": name, "x": packed(data.x_of(d)), "y": packed(d.values * factor),
                       "yaxis": "y" if i == 0 else f"y{i + 1}", "line": {"color": colour("measured"), "width": 1},
                       "hovertemplate": f"{name}: %{{y:.5g}} {unit}<extra></extra>"})
    count = max(d.stop for d in series.values()) - min(d.start for d in series.values())
    decimated = any(d.bucket_width for d in series.values())
    note = (f"{count:,} samples in view, min/max-decimated to ≤ {request.max_points:,} points per channel" if decimated
            else f"{count:,} samples in view, all shown")
    choices = [Choice(value=c, label=with_unit(c, display_unit(data.channels[c].unit, c in micro)[1]), shown=c in shown) for c in ys]
    refetch = Refetch(url=request.url(data.id, figure_id), zoom=True, choices=choices)
    hint = (hint + " " if hint else "") + ("Drag to zoom (finer data is fetched for the range), double-click to reset. "
                                           "The camera button saves PNG, the arrow SVG.")
    return Figure(id=figure_id, title=title, note=f"{note}. {hint}", figure={"data": traces, "layout": layout}, refetch=refetch)


def build(data: DatasetData, request: ViewRequest) -> Views:
    fig = figure(data, request)
    return Views(figures=[fig] if fig else [])

