"""The one place the dashboard's colours are defined.

Every page gets them as CSS custom properties (``--c-measured`` ...) rendered into ``base.html``,
and the JavaScript Plotly helpers read those properties back (``frontend/static/js/theme.js``), so
a meaning keeps one colour across tables, badges and plots. The Python figure builders in
:mod:`ddfs.pages.figures` use this module directly.
"""

from __future__ import annotations

from types import MappingProxyType

# Meaning -> colour. Chosen to stay distinguishable for the common colour-vision deficiencies
# (blue / vermilion / bluish green of the Okabe-Ito palette) and quiet on white.
COLOURS = MappingProxyType({
    "measured": "#0072b2",     # what the bench recorded
    "model": "#d55e00",        # the paper's 5-DOF DCG model (or the fitted model of a job)
    "model2": "#009e73",       # the second model: the normal 2-DOF model
    "selected": "#cc79a7",     # poles or points picked by an analysis
    "neutral": "#6b7280",      # axes, unselected poles, grid annotations
    "stage": "#374151",        # the stage outline in mode-shape views
    "axis_y2": "#56b4e9",      # second drive axis when both axes are measured (lighter "measured")
})

# Model identifiers of the API -> the colour meaning used for them.
MODEL_MEANING = MappingProxyType({"paper": "model", "two_dof": "model2"})


# Colours of many traces of one kind (an FRF viewer's responses), in order: the Okabe-Ito set, then
# four darker ones. Plots that draw more combine them with dashes (the FRF viewer: one per excitation).
TRACE_COLOURS = ("#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#7f3c8d", "#3d5a1e", "#a6761d", "#444444")


def css_variables() -> str:
    """``:root`` declarations for every colour, e.g. ``--c-measured: #0072b2;``, and the trace
    palette as ``--c-trace-0`` ... ``--c-trace-9``."""
    named = [f"--c-{name.replace('_', '-')}: {value};" for name, value in COLOURS.items()]
    return " ".join(named + [f"--c-trace-{k}: {value};" for k, value in enumerate(TRACE_COLOURS)])
