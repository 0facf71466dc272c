"""Measured FRFs (``<pair>_re``/``<pair>_im`` over frequency): magnitude in dB re 1 of the FRF's
own unit, coherence under it where the file has it, phase in degrees, over every frequency line.

One figure per quantity (unit): traces of different units never share an axis. A pair named
``<response>__<excitation>`` (frf_estimate's and the importers' naming) is one cell of the
figure's picker grid; colour follows the response, dash the excitation, so 10 x 4 traces stay
told apart. The first excitation's first eight responses are drawn by default.
"""

from __future__ import annotations


from ddfs.pages.figures.datasets import time_series
from ddfs.pages.figures.datasets.request import ViewRequest
from ddfs.pages.figures.spec import Choice, Figure, Refetch, Views, colour, packed
from ddfs.pages.figures.units import decibels, phase_deg
from ddfs.pages.theme import TRACE_COLOURS
from ddfs.services.dataset_data import DatasetData
from ddfs.services.errors import Invalid

DASHES = ("solid", "dash", "dot", "dashdot")
DEFAULT_TRACES = 8


def split_pair(pair: str) -> tuple[str, str]:
    """``("acc_3", "force_1")`` of ``"acc_3__force_1"``; ``(pair, "")`` without an excitation."""
    out, sep, inp = pair.rpartition("__")
    return (out, inp) if sep and out else (pair, "")


def pairs_of(data: DatasetData) -> list[str]:
    return [n[:-3] for n in data.channels if n.endswith("_re") and f"{n[:-3]}_im" in data.channels]


def _figure(data: DatasetData, request: ViewRequest, figure_id: str, unit: str, pairs: list[str]) -> Figure:
    outs = list(dict.fromkeys(split_pair(p)[0] for p in pairs))
    ins = list(dict.fromkeys(split_pair(p)[1] for p in pairs))
    picked = request.picked(figure_id)
    if picked is not None:
        unknown = [p for p in picked if p not in pairs]
        if unknown:
            raise Invalid(f"unknown FRF(s) {', '.join(unknown)} in {figure_id}; the FRFs of unit {unit or '–'} are: {', '.join(pairs)}")
        shown = [p for p in pairs if p in picked]
    else:
        shown = [p for p in pairs if split_pair(p)[1] == ins[0]][:DEFAULT_TRACES]
    coherence = [c for c in dict.fromkeys(f"{split_pair(p)[0]}__coh" for p in shown) if c in data.channels]
    if not coherence:
        coherence = [n for n in data.channels if "coh" in n.lower() and "__" not in n]
    values = data.raw(["frequency", *[f"{p}_{part}" for p in shown for part in ("re", "im")], *coherence])
    f = values["frequency"]
    rows = 3 if coherence else 2
    phase_axis = "y3" if rows == 3 else "y2"
    traces = []
    for p in shown:
        o, i = split_pair(p)
        line = {"color": TRACE_COLOURS[outs.index(o) % len(TRACE_COLOURS)], "dash": DASHES[ins.index(i) % len(DASHES)], "width": 1.3}
        h = values[f"{p}_re"] + 1j * values[f"{p}_im"]
        traces.append({"type": "scatter", "mode": "lines", "name": f"{o} / {i}" if i else o, "x": packed(f), "y": packed(decibels(h)),
                       "line": line, "legendgroup": p, "hovertemplate": f"%{{x:.4g}} Hz: %{{y:.1f}} dB<extra>{p}</extra>"})
        traces.append({"type": "scatter", "mode": "lines", "name": f"∠{p}", "x": packed(f), "y": packed(phase_deg(h)),
                       "yaxis": phase_axis, "line": {**line, "width": 1}, "legendgroup": p, "showlegend": False,
                       "hovertemplate": f"%{{x:.4g}} Hz: %{{y:.1f}} deg<extra>{p}</extra>"})
    for c in coherence:
        o = c.removesuffix("__coh")
        traces.append({"type": "scatter", "mode": "lines", "name": f"coherence {o}", "x": packed(f), "y": packed(values[c]), "yaxis": "y2",
                       "line": {"color": TRACE_COLOURS[outs.index(o) % len(TRACE_COLOURS)] if o in outs else colour("neutral"), "width": 1},
                       "legendgroup": f"coh-{o}", "showlegend": False})
    ref = f"dB re 1 {unit}" if unit else "dB"  # an FRF file without units says so
    quantity = f"{data.meta['quantity']} " if isinstance(data.meta.get("quantity"), str) else ""
    domains = ([0.5, 1], [0.32, 0.46], [0, 0.28]) if rows == 3 else ([0.42, 1], [0, 0.36])
    layout = {"height": 660, "hovermode": "x unified", "showlegend": True,
              "legend": {"orientation": "v", "x": 1.02, "xanchor": "left", "y": 1, "yanchor": "top", "font": {"size": 11}},
              "margin": {"l": 80, "r": 20, "t": 20, "b": 50},
              "xaxis": {"title": {"text": f"frequency ({data.channels['frequency'].unit or 'Hz'})"}, "type": "log", "anchor": phase_axis},
              "yaxis": {"title": {"text": f"{quantity}|H| ({ref})"}, "domain": domains[0]}}
    phase = {"title": {"text": "phase (deg)"}, "anchor": "x", "range": [-180, 180], "dtick": 90}
    if rows == 3:
        layout["yaxis2"] = {"title": {"text": "coherence (–)"}, "domain": domains[1], "anchor": "x", "range": [0, 1.05]}
        layout["yaxis3"] = phase | {"domain": domains[2]}
    else:
        layout["yaxis2"] = phase | {"domain": domains[1]}
    choices = [Choice(value=p, label=f"{split_pair(p)[0]} / {split_pair(p)[1]}" if split_pair(p)[1] else p, shown=p in shown,
                      row=split_pair(p)[0], column=split_pair(p)[1] or "–") for p in pairs]
    note = (f"{len(shown)} of {len(pairs)} FRFs, every one of {f.size:,} frequency lines. Magnitude in {ref}"
            + (", coherence under it" if coherence else "") + ", phase in degrees. Colour: response; dash: excitation. Pick traces above.")
    title = f"FRFs in {unit}" if unit else "FRFs"
    return Figure(id=figure_id, title=title, note=note, figure={"data": traces, "layout": layout},
                  refetch=Refetch(url=request.url(data.id, figure_id), choices=choices, log_x_toggle=True))


def build(data: DatasetData, request: ViewRequest) -> Views:
    pairs = pairs_of(data)
    if not pairs:
        return time_series.build(data, request)
    units = list(dict.fromkeys(data.channels[f"{p}_re"].unit for p in pairs))
    figures = [_figure(data, request, f"frf-{k + 1}", u, [p for p in pairs if data.channels[f"{p}_re"].unit == u])
               for k, u in enumerate(units) if request.wants(f"frf-{k + 1}")]
    return Views(figures=figures)
