"""What a view returns: figures (Plotly JSON) and tables with units, built on the server.

``GET /api/v1/jobs/{id}/figures`` sends a :class:`Views`; the one renderer in the browser
(``frontend/static/js/views.js``) draws it: Plotly for the figures (with the export buttons and
the house axis style), tables with units in the headers and a CSV download. The browser
computes nothing: every number on the page comes from here.

A view module (one per kind or per view, in this package) has ``build(job: ViewJob) -> Views``.
The helpers below keep units in one place: :func:`axis` and :func:`column` read the unit a
result model declares for a field (``json_schema_extra={"unit": ...}``).
"""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from ddfs.jobs.results import Result, unit_of
from ddfs.pages.figures.numbers import table_cell
from ddfs.pages.theme import COLOURS


class Column(BaseModel):
    key: str
    label: str
    unit: str | None = Field(None, description="Shown in the header; '' is dimensionless ('–'), None is not a quantity.")
    digits: int | None = Field(None, description="Significant digits shown (the CSV keeps the exact value).")


#: A table longer than this is shown folded to its first SUMMARY_ROWS rows (the rest one click
#: away, and all of them in its CSV) unless its view says which rows sum it up.
FOLD_AFTER = 10
SUMMARY_ROWS = 5


class Table(BaseModel):
    """A table of a view. Its numbers are sent as cells (``{"value", "text"}``, see
    :func:`.numbers.table_cell`): the page shows the server's text and never rounds."""

    id: str
    title: str
    columns: list[Column]
    rows: list[dict[str, Any]]
    note: str | None = None
    collapsed: bool = Field(False, description="Drawn folded under its title (a long table below a plot that sums it up).")
    summary_rows: int | None = Field(None, ge=0, description="Rows shown until the table is unfolded (the first ones; "
                                     "the view puts the rows that sum it up first). None: all.")
    summary: str | None = Field(None, description="One line that sums the table up, shown beside its folded title.")

    @model_validator(mode="after")
    def _shown(self) -> "Table":
        columns = {c.key: c for c in self.columns}
        self.rows = [{k: table_cell(v, digits=columns[k].digits, quantity=columns[k].unit is not None) if k in columns else v
                      for k, v in row.items()} for row in self.rows]
        if self.summary_rows is None and len(self.rows) > FOLD_AFTER:
            self.summary_rows = SUMMARY_ROWS
        return self


class Choice(BaseModel):
    """One checkbox of a figure's picker: the checked values are sent back as ``channels``."""

    value: str
    label: str
    shown: bool
    row: str | None = Field(None, description="Grid pickers: the row (an FRF's response).")
    column: str | None = Field(None, description="Grid pickers: the column (an FRF's excitation).")


class Refetch(BaseModel):
    """How the renderer asks the server for a figure again: on a zoom (the visible x range as
    ``x_min``/``x_max``, in the x axis's SI unit) and when the picker changes. The browser only
    sends the request; the server builds the new figure."""

    url: str = Field(description="GET this URL (it answers a Views with this one figure).")
    zoom: bool = False
    choices: list[Choice] = Field(default_factory=list)
    log_x_toggle: bool = Field(False, description="Offer a log/linear toggle of the x axis (drawing only).")


class Figure(BaseModel):
    id: str
    title: str
    figure: dict[str, Any] = Field(description="Plotly figure JSON: {data, layout}; axis titles carry their units.")
    note: str | None = None
    refetch: Refetch | None = Field(None, description="Interactive figures: how to rebuild them for a zoom or a pick.")
    fold: str | None = Field(None, description="Figures of one fold are drawn under this heading, folded (drawn when "
                             "unfolded): detail below the figures that answer the page's question.")


class Link(BaseModel):
    href: str
    text: str


class Action(BaseModel):
    """A button that calls the API (``method`` on ``href``, with the page's CSRF token) and then
    shows ``done``, whose ``{name}`` placeholders are filled from the JSON answer."""

    id: str
    label: str
    method: Literal["POST"] = "POST"
    href: str = Field(description="The API call, e.g. /api/v1/jobs/60/apply.")
    body: dict[str, Any] | None = Field(None, description="JSON body of the call (a job to submit); none when absent.")
    description: str | None = None
    done: Link = Field(description="Shown after success: href and text may hold {field} of the answer.")


class Views(BaseModel):
    """What a job's views built, drawn picture first: notes, the figures, actions, tables, the
    folded figures, links."""

    figures: list[Figure] = Field(default_factory=list)
    tables: list[Table] = Field(default_factory=list)
    notes: list[str] = Field(default_factory=list, description="Warnings and remarks of the analysis, shown as text.")
    links: list[Link] = Field(default_factory=list)
    actions: list[Action] = Field(default_factory=list, description="Buttons of the job page (not in the offline report).")

    def __add__(self, other: "Views") -> "Views":
        return Views(figures=self.figures + other.figures, tables=self.tables + other.tables,
                     notes=self.notes + other.notes, links=self.links + other.links, actions=self.actions + other.actions)


@dataclass(frozen=True)
class ViewJob:
    """A succeeded job as the views see it: the result typed by its kind's model."""

    id: int
    kind: str
    params: dict[str, Any]
    result: Result
    rig_id: int | None
    dataset_ids: tuple[int, ...]
    output_dataset_ids: tuple[int, ...]
    #: The rig revision the job ran on (None: no rig, or it was deleted). The views read its
    #: geometry, e.g. to show a printed table of the paper only beside the paper's machine.
    rig: Any = None


#: Legend and column names of the models (the API's identifiers are ``paper`` and ``two_dof``).
MODEL_TITLE = {"paper": "5-DOF model", "two_dof": "2-DOF model"}


#: Significant digits of the numbers a figure draws (the stored result keeps them all): 5 digits
#: are 0.01 Hz at 300 Hz, well below what a plot resolves, and halve the JSON a page receives.
PLOT_DIGITS = 5


def drawn(values, digits: int = PLOT_DIGITS) -> list:
    """``values`` rounded to ``digits`` significant digits for drawing (None and NaN become None).

    Vectorised: each value is scaled by an exact power of ten, rounded to an integer and scaled
    back, which gives the same double as ``float(f"{v:.{digits}g}")`` (the nearest double to the
    rounded decimal; a value within an ulp of a decimal tie may round the other way) at a
    fraction of the cost on the FRF overlays' arrays.
    """
    a = np.array([np.nan if v is None else v for v in values], dtype=float) if not isinstance(values, np.ndarray) else values.astype(float)
    out = np.full(a.shape, np.nan)
    ok = np.isfinite(a) & (a != 0)
    exp = digits - 1 - np.floor(np.log10(np.abs(a[ok])))
    up, down = exp >= 0, exp < 0
    v = a[ok]
    r = np.empty_like(v)
    r[up] = np.round(v[up] * 10.0 ** exp[up]) / 10.0 ** exp[up]
    r[down] = np.round(v[down] / 10.0 ** -exp[down]) * 10.0 ** -exp[down]
    out[ok] = r
    out[a == 0] = 0.0
    values_out = out.tolist()
    if not np.all(np.isfinite(out)):
        values_out = [x if math.isfinite(x) else None for x in values_out]
    return values_out


def with_unit(name: str, unit: str | None) -> str:
    """``"force (N)"``; ``"delta (–)"`` for a dimensionless quantity."""
    return name if unit is None else f"{name} ({unit or '–'})"


def axis(name: str, unit: str | None = None, *, model: type[BaseModel] | None = None, field: str | None = None, **extra: Any) -> dict[str, Any]:
    """A Plotly axis whose title carries the unit, given or read from ``model.field``."""
    if model is not None:
        unit = unit_of(model, field or name)
    return {"title": {"text": with_unit(name, unit)}, **extra}


def column(key: str, label: str | None = None, *, model: type[BaseModel] | None = None, unit: str | None = None,
           digits: int | None = None) -> Column:
    """A table column; its unit is read from ``model`` (the field ``key``) when given."""
    if model is not None:
        unit = unit_of(model, key)
    return Column(key=key, label=label or key, unit=unit, digits=digits)


def colour(meaning: str) -> str:
    """The house colour of a meaning (``measured``, ``model`` ...), as in the CSS."""
    return COLOURS[meaning]


def figure(id: str, title: str, data: list[dict[str, Any]], *, x: dict[str, Any], y: dict[str, Any], height: int = 420,
           note: str | None = None, fold: str | None = None, **layout: Any) -> Figure:
    """A 2-D figure: the traces and the two axes (built with :func:`axis`)."""
    return Figure(id=id, title=title, note=note, fold=fold,
                  figure={"data": data, "layout": {"height": height, "xaxis": x, "yaxis": y, **layout}})


def packed(values: Any) -> dict[str, str]:
    """A float64 array as Plotly's typed-array spec (``{dtype, bdata}``, base64 of the little-endian
    bytes): a third of the JSON text of the numbers, exact, and decoded by Plotly without parsing
    a number; NaN draws a gap."""
    return {"dtype": "f8", "bdata": base64.b64encode(np.ascontiguousarray(values, dtype="<f8").tobytes()).decode()}
