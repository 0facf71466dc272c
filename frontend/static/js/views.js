// The one renderer of server-built views: GET /api/v1/jobs/{id}/figures, GET
// /api/v1/datasets/{id}/figures (and the rig page's Table 3) send {figures, tables, notes, links,
// actions}; this draws them as they are. Figures get the house style and the PNG/SVG export
// buttons, tables their units in the headers and a CSV download. Every number comes from the
// server (ddfs/pages/figures/): nothing is computed here. A figure with `refetch` is interactive,
// and what is interactive is UI only: a zoom or a pick asks the server for the figure again (the
// visible range as x_min/x_max, the picked channels), and the answer replaces it.

import { api, el } from "./api.js";
import { renderTable } from "./tables.js";
import { axis, config, layout, whenPlotly } from "./theme.js";

// A cell the server rounded (ddfs/pages/figures/numbers.py) is {value, text}: the text is shown,
// the exact value goes to the CSV. Every number of a view's table arrives so: nothing is rounded here.
const isCell = (v) => v !== null && typeof v === "object" && "text" in v;
/** Links shown as a list; more are folded under "Sources (n)". */
const LINKS_SHOWN = 4;

// A number inside a text (a note, a cell of words): kept on one line, never broken at its "e-".
const NUMBER = /[-+]?\(?\d[\d.,]*(?: ± [\d.]+\)?)?(?:e[-+]?\d+)?/g;
export function unbroken(text) {
  const s = String(text);
  const out = [];
  let at = 0;
  for (const m of s.matchAll(NUMBER)) {
    if (!/e[-+]|\d-/.test(m[0]) && !m[0].includes(" ± ")) continue;  // only tokens a browser would break
    out.push(s.slice(at, m.index), el("span", { class: "nobr" }, m[0]));
    at = m.index + m[0].length;
  }
  out.push(s.slice(at));
  return out.filter((x) => x !== "");
}

/** Characters of a cell of words past which it shows one line, the rest a click away (a
 * candidate's "why not a mode" is a paragraph: whole, it made each row twenty lines tall). */
const CELL_SHOWN = 90;
/** A cell of words up to this long is kept on one line ("not stable" in two lines doubled its row). */
const CELL_WORD = 28;

function textCell(v) {
  const text = String(v);
  if (text.length <= CELL_WORD) return el("span", { class: "nobr" }, text);  // a verdict, a name: one line
  if (text.length <= CELL_SHOWN) return unbroken(text);
  const box = el("div", { class: "long-text", tabindex: "0", role: "button", "aria-expanded": "false", title: "Click to show it all" }, unbroken(text));
  const toggle = () => { const open = box.classList.toggle("open"); box.setAttribute("aria-expanded", String(open)); };
  box.addEventListener("click", toggle);
  box.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") { e.preventDefault(); toggle(); } });
  return box;
}

/** A table of a view: its title, then its summary rows with the rest one click away ("Show all"),
 * or folded whole under its title (`collapsed`). The
 * CSV download holds every row, exact. */
function tableNode(table, name) {
  const columns = table.columns.map((c) => ({ key: c.key, label: c.label, unit: c.unit ?? undefined,
    num: table.rows.some((r) => isCell(r[c.key]) && typeof r[c.key].value === "number"),
    value: (r) => (isCell(r[c.key]) ? r[c.key].value : r[c.key]),
    format: (v, r) => (isCell(r[c.key]) ? r[c.key].text : v == null ? "–" : textCell(v)) }));
  const rendered = renderTable(columns, table.rows, { csvName: `${name}-${table.id}` });
  const rows = [...rendered.querySelectorAll("tbody tr")];
  const shown = table.summary_rows ?? rows.length;
  const body = [el("div", { class: "scroll-x" }, rendered)];
  if (shown < rows.length) {
    rows.slice(shown).forEach((r) => { r.hidden = true; r.dataset.folded = "1"; });
    const more = el("button", { type: "button", class: "btn btn-quiet show-rows", "aria-expanded": "false" }, `Show all ${rows.length} rows`);
    more.addEventListener("click", () => {
      const open = more.getAttribute("aria-expanded") !== "true";
      rows.slice(shown).forEach((r) => { r.hidden = !open; });
      more.setAttribute("aria-expanded", String(open));
      more.textContent = open ? `Show the first ${shown} rows` : `Show all ${rows.length} rows`;
    });
    body.push(el("p", { class: "table-more" }, more, el("span", { class: "muted" }, ` ${rows.length - shown} more in the table and its CSV`)));
  }
  if (table.note) body.push(el("p", { class: "muted" }, unbroken(table.note)));
  const summary = table.summary ? el("span", { class: "muted" }, ` · ${table.summary}`) : null;
  if (table.collapsed) {
    return el("details", { class: "result-block", dataset: { view: `table-${table.id}` } },
      el("summary", {}, el("h3", { class: "inline" }, table.title), el("span", { class: "muted" }, ` (${table.rows.length} rows)`), summary), ...body);
  }
  return el("div", { class: "result-block", dataset: { view: `table-${table.id}` } }, el("h3", {}, table.title, summary), ...body);
}

/** A button that calls the API (CSRF as every form: api() adds the token) and then links to what it made. */
function actionNode(action) {
  const status = el("span", { class: "status", role: "status" });
  const button = el("button", { type: "button", class: "btn btn-primary", dataset: { action: action.id } }, action.label);
  const fill = (text, answer) => text.replace(/\{(\w+)\}/g, (m, k) => (k in answer ? String(answer[k]) : m));
  button.addEventListener("click", async () => {
    button.disabled = true; status.textContent = "Working…"; status.className = "status";
    try {
      const answer = await api(action.href, { method: action.method, body: action.body ?? undefined });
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

/** The picker of a refetched figure: checkboxes, or a rows x columns grid (an FRF's responses
 * x excitations) when the choices name their row and column. */
function pickerNode(fig, picked, onChange) {
  const choices = fig.refetch.choices || [];
  if (!choices.length) return null;
  const box = (c) => {
    const input = el("input", { type: "checkbox", checked: c.shown, value: c.value, "data-pair": c.value, "aria-label": c.label });
    input.addEventListener("change", () => { input.checked ? picked.add(c.value) : picked.delete(c.value); onChange(); });
    return input;
  };
  if (!choices.some((c) => c.row != null)) {
    return el("div", { class: "plot-controls", dataset: { picker: fig.id } }, choices.map((c) => el("label", {}, box(c), c.label)));
  }
  const rows = [...new Set(choices.map((c) => c.row))], cols = [...new Set(choices.map((c) => c.column))];
  const table = el("table", { class: "frf-grid", dataset: { picker: fig.id } },
    el("thead", {}, el("tr", {}, el("th", {}, "response \\ excitation"), cols.map((c) => el("th", { class: "mono" }, c)))),
    el("tbody", {}, rows.map((r) => el("tr", {}, el("th", { class: "mono", scope: "row" }, r),
      cols.map((c) => { const choice = choices.find((x) => x.row === r && x.column === c); return el("td", {}, choice ? box(choice) : ""); })))));
  return el("details", { class: "frf-channels", open: choices.length <= 24 },
    el("summary", {}, `${choices.length} traces (${rows.length} responses x ${cols.length} excitations): pick the traces`), table);
}

/** Draw one figure, wired for its zoom, picker and log toggle when it declares `refetch`. */
async function drawFigure(Plotly, container, fig, name) {
  const plot = el("div", { class: "plot", dataset: { view: `figure-${fig.id}` } });
  const note = el("p", { class: "muted", role: "status", "aria-live": "polite" }, fig.note || "");
  const block = el("div", { class: "result-block" }, el("h3", {}, fig.title));
  container.append(block);
  const draw = (f) => Plotly.react(plot, f.figure.data, styled(f.figure.layout || {}), config(`${name}-${fig.id}`));
  const r = fig.refetch;
  if (r) {
    const state = { range: null, picked: new Set((r.choices || []).filter((c) => c.shown).map((c) => c.value)), controller: null, timer: null };
    const refetch = async () => {
      note.textContent = "loading…";
      state.controller?.abort();
      state.controller = new AbortController();
      const query = { channels: r.choices?.length ? [...state.picked] : undefined,
        x_min: state.range?.[0], x_max: state.range?.[1] };
      if (r.choices?.length && !state.picked.size) { note.textContent = "Pick at least one trace."; return; }
      try {
        const views = await api(r.url, { query, signal: state.controller.signal });
        const next = views.figures.find((f) => f.id === fig.id);
        await draw(next);
        note.textContent = next.note || "";
      } catch (err) { if (err.name !== "AbortError") note.textContent = err.text || String(err); }
    };
    const picker = pickerNode(fig, state.picked, refetch);
    if (picker) block.append(picker);
    if (r.log_x_toggle) {
      const log = () => (fig.figure.layout.xaxis || {}).type === "log";
      const button = el("button", { type: "button", class: "btn", dataset: { scale: fig.id }, "aria-pressed": String(log()) }, log() ? "Frequency: log" : "Frequency: linear");
      button.addEventListener("click", () => {
        const next = plot.layout.xaxis.type === "log" ? "linear" : "log";
        button.textContent = next === "log" ? "Frequency: log" : "Frequency: linear";
        button.setAttribute("aria-pressed", String(next === "log"));
        Plotly.relayout(plot, { "xaxis.type": next });
      });
      block.append(button);
    }
    block.append(plot, note);
    await draw(fig);
    if (r.zoom) {
      plot.on("plotly_relayout", (ev) => {
        let next;
        if (ev["xaxis.autorange"]) next = null;
        else if (ev["xaxis.range[0]"] !== undefined) next = [Number(ev["xaxis.range[0]"]), Number(ev["xaxis.range[1]"])];
        else if (Array.isArray(ev["xaxis.range"])) next = ev["xaxis.range"].map(Number);
        else return;
        state.range = next;
        clearTimeout(state.timer);
        state.timer = setTimeout(refetch, 120);
      });
    }
  } else {
    block.append(plot, note);
    await draw(fig);
  }
  // the page's first drawn plot, for the page benchmarks (bench/bench_pages.py, bench_campaign.py)
  if (!performance.getEntriesByName("ddfs:first-plot").length) performance.mark("ddfs:first-plot");
}

/** Figures of one `fold` drawn under one folded heading, drawn when it is first opened (a
 * campaign's MAC matrices or FRF overlays: one click away, not twenty plots tall). */
function foldNode(Plotly, title, figures, name, deferred) {
  const box = el("div", {});
  const details = el("details", { class: "result-block figure-fold", dataset: { fold: title } },
    el("summary", {}, el("h3", { class: "inline" }, title), el("span", { class: "muted" }, ` (${figures.length} figure${figures.length === 1 ? "" : "s"})`)), box);
  let drawn = false;
  details.addEventListener("toggle", async () => {
    if (!details.open || drawn) return;
    drawn = true;
    // a figure the page was sent without its data (`deferred`) is fetched now
    for (const fig of figures) await drawFigure(Plotly, box, fig.deferred ? await deferred(fig.id) : fig, name);
    details.dataset.state = "drawn";
  });
  return details;
}

/** Characters of a warning shown before the rest is folded (a list of 20 unpaired modes is one
 * click away, not a screen of text). */
const NOTE_SHOWN = 240;

/** A warning of a view: whole when short; else its head (to a word boundary) with the whole
 * text one click away. */
function noteNode(note) {
  const text = String(note);
  if (text.length <= NOTE_SHOWN) return el("p", { class: "notice" }, unbroken(text));
  const cut = text.lastIndexOf(" ", NOTE_SHOWN);
  return el("details", { class: "notice long-note" },
    el("summary", {}, unbroken(text.slice(0, cut)), el("span", { class: "muted" }, ` … (${text.length - cut} more characters)`)),
    el("p", {}, unbroken(text)));
}

/** Draw `views` into `container`; `name` prefixes the export and CSV file names.
 *
 * The picture first: the figures, then the warnings, then the tables (each folded to its summary
 * rows; `foldTables` folds them all under one line, where a page sums several views up), then the figures the
 * view folded (`fold`), then the sources; a button that calls the API (an action) stands right
 * under the figures (not on a `readOnly` page: a viewer's). A folded figure sent without its data
 * (`deferred: true`) is got from `deferred(id)` when its fold is first opened. */
export async function renderViews(container, views, { name = "result", foldTables = false, readOnly = false, deferred = null } = {}) {
  const notes = (views.notes || []).map(noteNode);
  const figures = views.figures || [];
  const lead = figures.filter((f) => !f.fold);
  const folds = new Map();
  for (const f of figures.filter((x) => x.fold)) folds.set(f.fold, [...(folds.get(f.fold) || []), f]);
  const list = views.tables || [];
  const tables = foldTables && list.length
    ? el("details", { class: "result-block view-tables", dataset: { view: "tables" } },
      el("summary", {}, el("h3", { class: "inline" }, `The numbers: ${list.length} table${list.length === 1 ? "" : "s"}`),
        el("span", { class: "muted" }, ` (${list.map((t) => t.title).join("; ")})`)),
      list.map((t) => tableNode(t, name)))
    : el("div", { class: "view-tables" }, list.map((t) => tableNode(t, name)));
  const tail = el("div", { class: "view-tail" });
  const links = views.links || [];
  if (links.length > LINKS_SHOWN) {
    tail.append(el("details", { class: "result-block sources" }, el("summary", {}, `Sources (${links.length})`),
      el("ul", { class: "links-list" }, links.map((link) => el("li", {}, el("a", { href: link.href }, link.text))))));
  } else {
    for (const link of links) tail.append(el("p", {}, el("a", { href: link.href }, link.text)));
  }
  // three or more leading figures stand two abreast on a wide screen (app.css): the answer within three screens
  const leadBox = el("div", { class: lead.length >= 3 ? "view-figures abreast" : "view-figures" });
  // the picture first; the analysis' warnings under it (above it when there is no figure)
  container.append(...(lead.length ? [leadBox, ...notes] : [...notes, leadBox]), ...(readOnly ? [] : views.actions || []).map(actionNode), tables);
  if (!figures.length) { container.append(tail); return; }
  const Plotly = await whenPlotly();
  for (const fig of lead) await drawFigure(Plotly, leadBox, fig, name);
  for (const [title, group] of folds) container.append(foldNode(Plotly, title, group, name, deferred));
  container.append(tail);
}
