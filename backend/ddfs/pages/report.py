"""Self-contained HTML reports and CSV tables of any view.

A report is one HTML file that opens offline: the Plotly.js "basic" bundle (the one the pages
load, 1.2 MB) is written into it, the figures are embedded as JSON and drawn by a few lines
of script, and the tables are rendered to HTML here with their units in the headers. Nothing
is fetched when it opens, so it can be mailed, archived or opened on a machine without the
lab network.

This is the one place where HTML carries inline ``<script>``: a standalone file has no server
to load scripts from. The pages themselves never do (their Content-Security-Policy forbids it);
reports are served as downloads (``Content-Disposition: attachment``).

Views are the plain-JSON shape the pages draw: ``{"figures": [{"id", "title", "figure",
"note"}], "tables": [{"id", "title", "columns": [{"key", "label", "unit", "digits"}], "rows",
"note"}], "notes": [...], "links": [...]}``.
"""

from __future__ import annotations

import datetime as _dt
import html
import json
from pathlib import Path
from typing import Any, Mapping

from ddfs import __version__
from ddfs.ingest.csv_writer import rows_csv
from ddfs.pages.figures.numbers import table_cell

__all__ = ["report_html", "table_html", "table_csv", "PLOTLY_BASIC"]

PLOTLY_BASIC = Path(__file__).resolve().parents[3] / "frontend" / "static" / "vendor" / "plotly-basic.min.js"

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.15em; margin-top: 2em; }
table { border-collapse: collapse; font-size: 0.9em; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f3f3f3; } td.text, th.text { text-align: left; }
.note { color: #555; font-size: 0.9em; } .meta { color: #777; font-size: 0.85em; }
.plot { width: 100%; min-height: 380px; }
"""

# Draws every embedded figure; the same layout defaults as the pages (units are in the axis
# titles the server wrote).
_DRAW = """
(function () {
  var figures = JSON.parse(document.getElementById("report-figures").textContent);
  figures.forEach(function (f, i) {
    var layout = Object.assign({margin: {t: 30, r: 20, b: 50, l: 70}}, f.figure.layout || {});
    Plotly.newPlot("figure-" + i, f.figure.data, layout, {displaylogo: false, responsive: true});
  });
  document.body.setAttribute("data-plots-drawn", String(figures.length));
})();
"""


def _cell(value: Any, digits: int | None) -> tuple[str, bool]:
    """Text of a table cell and whether it is a number (right-aligned)."""
    if value is None:
        return "–", False
    # a view's table sends its numbers as cells already; a table of another origin is rounded
    # here by the same rule (ddfs.pages.figures.numbers)
    shown = table_cell(value, digits=digits)
    if isinstance(shown, Mapping) and "text" in shown:
        exact = shown.get("value")
        return str(shown["text"]), isinstance(exact, (int, float)) and not isinstance(exact, bool)
    return str(shown), False


def _header(column: Mapping[str, Any]) -> str:
    unit = column.get("unit")
    label = str(column.get("label") or column["key"])
    return label if unit is None else f"{label} ({unit or '–'})"


def table_html(table: Mapping[str, Any]) -> str:
    """One view table as an HTML ``<table>`` with units in the headers."""
    cols = table["columns"]
    out = [f"<h2>{html.escape(table['title'])}</h2>"]
    if table.get("note"):
        out.append(f"<p class=\"note\">{html.escape(table['note'])}</p>")
    out.append("<table><thead><tr>" + "".join(f"<th>{html.escape(_header(c))}</th>" for c in cols) + "</tr></thead><tbody>")
    for row in table["rows"]:
        cells = []
        for c in cols:
            text, numeric = _cell(row.get(c["key"]), c.get("digits"))
            cells.append(("<td>" if numeric else "<td class=\"text\">") + html.escape(text) + "</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def _exact(value: Any) -> Any:
    """The exact value of a cell (a rounded cell keeps it beside its text)."""
    return value.get("value") if isinstance(value, Mapping) and "text" in value else value


def table_csv(table: Mapping[str, Any]) -> str:
    """One view table as CSV (the product's one writer, :mod:`ddfs.ingest.csv_writer`): a header
    row with units, exact values (no rounding), text cells neutralised."""
    cols = table["columns"]
    return rows_csv([_header(c) for c in cols], ([_exact(row.get(c["key"])) for c in cols] for row in table["rows"]))


def _script_json(value: Any) -> str:
    """JSON that cannot end the ``<script>`` element it sits in."""
    return json.dumps(value, separators=(",", ":")).replace("</", "<\\/").replace("<!--", "<\\!--")


def report_html(views: Mapping[str, Any], *, title: str, subtitle: str = "", links: list[tuple[str, str]] = ()) -> str:
    """The views as one self-contained HTML document (figures, tables, notes; no network).

    Parameters
    ----------
    views : mapping
        ``{"figures", "tables", "notes"}`` as the pages receive them.
    title, subtitle : str
    links : list of (text, url)
        Where the numbers come from (job, datasets, rig), written as plain references.
    """
    figures = list(views.get("figures") or [])
    parts = ["<!DOCTYPE html>", "<html lang=\"en\"><head><meta charset=\"utf-8\">",
             f"<title>{html.escape(title)}</title>", f"<style>{_STYLE}</style>",
             f"<script>{PLOTLY_BASIC.read_text(encoding='utf-8')}</script>", "</head><body>",
             f"<h1>{html.escape(title)}</h1>"]
    if subtitle:
        parts.append(f"<p>{html.escape(subtitle)}</p>")
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    parts.append(f"<p class=\"meta\">DDFS Lab {html.escape(__version__)}, exported {stamp}. All quantities SI unless a header says otherwise.</p>")
    if links:
        parts.append("<p class=\"meta\">Sources: " + "; ".join(f"{html.escape(t)} ({html.escape(u)})" for t, u in links) + "</p>")
    for note in views.get("notes") or []:
        parts.append(f"<p class=\"note\">{html.escape(str(note))}</p>")
    for i, f in enumerate(figures):
        parts.append(f"<h2>{html.escape(f['title'])}</h2>")
        if f.get("note"):
            parts.append(f"<p class=\"note\">{html.escape(f['note'])}</p>")
        parts.append(f"<div class=\"plot\" id=\"figure-{i}\"></div>")
    for t in views.get("tables") or []:
        parts.append(table_html(t))
    parts.append(f"<script type=\"application/json\" id=\"report-figures\">{_script_json(figures)}</script>")
    parts.append(f"<script>{_DRAW}</script>")
    parts.append("</body></html>")
    return "\n".join(parts)


