// The one renderer of server-built views: GET /api/v1/jobs/{id}/figures (and the rig page's
// Table 3) send {figures, tables, notes, links, actions}; this draws them as they are. Figures get the
// house style and the PNG/SVG export buttons, tables their units in the headers and a CSV
// download. Every number comes from the server (ddfs/pages/figures/): nothing is computed here.

import { api, el } from "./api.js";
import { fmt, renderTable } from "./tables.js";
import { axis, config, layout, whenPlotly } from "./theme.js";

// A cell the server rounded (ddfs/pages/figures/numbers.py) is {value, text}: the text is shown,
// the exact value goes to the CSV.
const isCell = (v) => v !== null && typeof v === "object" && "text" in v;

function tableNode(table, name) {
  const columns = table.columns.map((c) => ({ key: c.key, label: c.label, unit: c.unit ?? undefined,
    num: table.rows.some((r) => typeof r[c.key] === "number" || (isCell(r[c.key]) && typeof r[c.key].value === "number")),
    value: (r) => (isCell(r[c.key]) ? r[c.key].value : r[c.key]),
    format: (v, r) => (isCell(r[c.key]) ? r[c.key].text : fmt(v, c.digits || undefined)) }));
  const body = [el("div", { class: "scroll-x" }, renderTable(columns, table.rows, { csvName: `${name}-${table.id}` })),
    table.note ? el("p", { class: "muted" }, table.note) : null];
  if (table.collapsed) {
    return el("details", { class: "result-block", dataset: { view: `table-${table.id}` } },
      el("summary", {}, el("h3", { class: "inline" }, `${table.title} (${table.rows.length} rows)`)), ...body);
  }
  return el("div", { class: "result-block", dataset: { view: `table-${table.id}` } }, el("h3", {}, table.title), ...body);
}

/** A button that calls the API (CSRF as every form: api() adds the token) and then links to what it made. */
function actionNode(action) {
  const status = el("span", { class: "status", role: "status" });
  const button = el("button", { type: "button", class: "btn btn-primary", dataset: { action: action.id } }, action.label);
  const fill = (text, answer) => text.replace(/\{(\w+)\}/g, (m, k) => (k in answer ? String(answer[k]) : m));
  button.addEventListener("click", async () => {
    button.disabled = true; status.textContent = "Working…"; status.className = "status";
    try {
      const answer = await api(action.href, { method: action.method });
      status.replaceChildren(el("a", { href: fill(action.done.href, answer), dataset: { done: action.id } }, fill(action.done.text, answer)));
      status.className = "status ok";
    } catch (err) {
      button.disabled = false;
      status.textContent = err.text || err.message || String(err); status.className = "status failed";
    }
  });
  return el("div", { class: "result-block action", dataset: { view: `action-${action.id}` } },
    el("p", {}, button, " ", status), action.description ? el("p", { class: "muted" }, action.description) : null);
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
  for (const action of views.actions || []) container.append(actionNode(action));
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
