"""The rig page's sweeps as server-built views: natural frequencies against Z_g (a group per
X_g) and against X_g (a group per Z_g), both models, each measured mode drawn only in the group
of its own fixed coordinate. A legend click shows or hides a whole group."""

from __future__ import annotations

import numpy as np

from ddfs.pages.figures.numbers import scaled
from ddfs.pages.figures.spec import MODEL_TITLE, Figure, Views, axis, colour, drawn, figure
from ddfs.pages.figures.units import MM
from ddfs.pages.theme import MODEL_MEANING
from ddfs.services.rig_sweeps import SWEEP_POINTS, RigSweeps, SweepGroup

_DASHES = ("solid", "dash", "dot", "dashdot", "longdash", "longdashdot")
_SYMBOLS = ("circle", "square", "diamond", "triangle-up", "cross", "star")


def _group_label(g: SweepGroup) -> str:
    return f"{g.other} = {scaled(g.fixed, MM)}" + (" (the rig's)" if g.is_rig_value else "")


def _traces(g: SweepGroup, k: int) -> list[dict]:
    group = f"{g.other}={g.fixed:.6g}"
    label = _group_label(g)
    traces = []
    for model, res in g.sweeps.items():
        x = drawn(MM(res.values[g.axis]))
        freqs = res.frequencies_hz
        top = float(np.max(freqs)) if freqs.size else 0.0
        elastic = [r for r in range(freqs.shape[-1]) if np.max(freqs[:, r]) > 1e-6 * top]  # not the rigid-body mode
        for j, r in enumerate(elastic):
            traces.append({"type": "scatter", "mode": "lines", "name": f"{MODEL_TITLE[model]}, {label}", "legendgroup": group,
                           "legendgrouptitle": {"text": label}, "showlegend": j == 0, "x": x, "y": drawn(freqs[:, r]),
                           "line": {"color": colour(MODEL_MEANING[model]), "dash": _DASHES[k % len(_DASHES)], "width": 1.8},
                           "hovertemplate": f"{res.names[r]}: %{{y:.1f}} Hz at {g.axis} = %{{x:.0f}} mm<extra>{MODEL_TITLE[model]}, {label}</extra>"})
    if g.measured:
        traces.append({"type": "scatter", "mode": "markers", "name": f"measured, {label}", "legendgroup": group,
                       "legendgrouptitle": {"text": label},
                       "x": drawn([MM(getattr(p, g.axis)) for p in g.measured]), "y": drawn([p.frequency_hz for p in g.measured]),
                       "customdata": [[round(MM(getattr(p, g.other)), 3), ", ".join(p.sources)] for p in g.measured],
                       "marker": {"color": colour("measured"), "symbol": _SYMBOLS[k % len(_SYMBOLS)], "size": 8},
                       "hovertemplate": f"%{{y:.1f}} Hz at {g.axis} = %{{x:.0f}} mm, {g.other} = %{{customdata[0]}} mm"
                                        "<br>from %{customdata[1]}<extra>measured</extra>"})
    return traces


def _figure(s: RigSweeps, ax: str) -> Figure:
    groups = [g for g in s.groups if g.axis == ax]
    other = groups[0].other if groups else ("X_g" if ax == "Z_g" else "Z_g")
    traces = [t for k, g in enumerate(groups) for t in _traces(g, k)]
    what = "height Z_g" if ax == "Z_g" else "offset X_g"
    return figure(f"sweep_{ax}", f"Natural frequencies against the centre-of-gravity {what}, one group per {other}", traces,
                  x=axis(f"centre-of-gravity {ax}", MM.unit), y=axis("natural frequency", "Hz", rangemode="tozero"), height=460,
                  legend={"orientation": "v", "x": 1.02, "y": 1, "groupclick": "togglegroup"},
                  note=f"Lines: both models' modes tracked by MAC ({SWEEP_POINTS} points); markers: measured modes at that {other} "
                       "only. Click a legend entry to hide or show its group.")


def sweep_views(s: RigSweeps) -> Views:
    notes = list(s.notes)
    if not s.n_measured:
        notes.append("No measured modes for this rig yet (modal_table datasets or modal_extract jobs): the models only.")
    return Views(figures=[_figure(s, "Z_g"), _figure(s, "X_g")], notes=notes)
