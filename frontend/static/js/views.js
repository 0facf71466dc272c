// The one renderer of server-built views: GET /api/v1/jobs/{id}/figures (and the rig page's
// Table 3) send {figures, tables, notes, links}; this draws them as they are. Figures get the
// house style and the PNG/SVG export buttons, tables their units in the headers and a CSV
// download. Every number comes from the server (ddfs/pages/figures/): nothing is computed here.

import { el } from "./api.js";
import { fmt, renderTable } from "./tables.js";
import { axis, config, layout, whenPlotly } from "./theme.js";

function tableNode(table, name) {
  const columns = table.columns.map((c) => ({ key: c.key, label: c.label, unit: c.unit ?? undefined,
    num: table.rows.some((r) => typeof r[c.key] === "number"), format: c.digits ? (v) => fmt(v, c.digits) : undefined }));
  return el("div", { class: "result-block", dataset: { view: `table-${table.id}` } },
    el("h3", {}, table.title), el("div", { class: "scroll-x" }, renderTable(columns, table.rows, { csvName: `${name}-${table.id}` })),
    table.note ? el("p", { class: "muted" }, table.note) : null);
}

/** The server's layout over the house style; axis titles (with their units) come from the server. */
function styled(figLayout) {
  const out = layout({ ...figLayout });
  for (const key of Object.keys(figLayout)) {
    if (/^[xy]axis\d*$/.test(key)) out[key] = axis(figLayout[key].title?.text ?? "", figLayout[key]);
  }
  return out;
}

/** Draw `views` into `container`; `name` prefixes the export and CSV file names. */
export async function renderViews(container, views, { name = "result" } = {}) {
  for (const note of views.notes || []) container.append(el("p", { class: "notice" }, note));
  for (const link of views.links || []) container.append(el("p", {}, el("a", { href: link.href }, link.text)));
  for (const table of views.tables || []) container.append(tableNode(table, name));
  if (!(views.figures || []).length) return;
  const Plotly = await whenPlotly();
  for (const fig of views.figures) {
    const plot = el("div", { class: "plot", dataset: { view: `figure-${fig.id}` } });
    container.append(el("div", { class: "result-block" }, el("h3", {}, fig.title), plot, fig.note ? el("p", { class: "muted" }, fig.note) : null));
    await Plotly.newPlot(plot, fig.figure.data, styled(fig.figure.layout || {}), config(`${name}-${fig.id}`));
    // the page's first drawn plot, for the page benchmarks (bench/bench_campaign.py)
    if (!performance.getEntriesByName("ddfs:first-plot").length) performance.mark("ddfs:first-plot");
  }
}
