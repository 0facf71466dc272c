// Tables: build them from rows, and give every table.data a "Download CSV" link.

import { el } from "./api.js";

/** A raw value as text, not rounded: numbers are rounded on the server only
 * (ddfs/pages/figures/numbers.py), which sends every number of a view as {value, text}; what
 * reaches this is an API value shown as stored (an id, a count, a coordinate in m). */
export function fmt(v) {
  if (v === null || v === undefined || v === "") return "–";
  if (typeof v === "object") return JSON.stringify(v);
  return String(v);
}

// A cell a spreadsheet would run as a formula gets a leading ' (OWASP's CSV-injection rule, as
// ddfs.ingest.csv_writer does for every CSV the server sends); plain numbers such as -1.5 stay numbers.
const FORMULA_START = /^[=+\-@\t\r\n]/;
const PLAIN_NUMBER = /^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$/;

export function csvCell(text) {
  let s = String(text ?? "");
  if (FORMULA_START.test(s) && !PLAIN_NUMBER.test(s)) s = `'${s}`;
  return /[",\n\r]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}

/** CSV of a rendered table; cells may carry the exact value in data-value (not the rounded text). */
export function tableToCsv(table) {
  const lines = [];
  for (const row of table.querySelectorAll("tr")) {
    lines.push([...row.children].map((c) => csvCell(c.dataset.value ?? c.textContent.trim())).join(","));
  }
  return lines.join("\r\n") + "\r\n";
}

export function downloadText(text, filename, type = "text/csv") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = el("a", { href: url, download: filename });
  document.body.append(a); a.click(); a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

export function enhanceTable(table) {
  if (table.dataset.enhanced) return;
  table.dataset.enhanced = "1";
  const name = table.dataset.csvName || "table";
  const button = el("button", { type: "button", class: "csv-link", title: "Download this table as CSV" }, "Download CSV");
  button.addEventListener("click", () => downloadText(tableToCsv(table), `${name}.csv`));
  const wrap = el("div", { class: "table-wrap" });
  table.replaceWith(wrap);
  wrap.append(table, el("div", { class: "table-tools" }, button));
}

export function enhanceTables(root = document) {
  root.querySelectorAll("table.data").forEach(enhanceTable);
}

/**
 * columns: [{key, label, unit?, num?, format?(value,row) -> string|Node, value?(row)}]
 * The header shows "label (unit)"; pass unit "" for a dimensionless quantity and leave it
 * undefined for a column that is not a quantity (names, links).
 */
export function renderTable(columns, rows, { csvName = "table", empty = "No rows." } = {}) {
  if (!rows.length) return el("p", { class: "muted" }, empty);
  const head = el("tr", {}, columns.map((c) => el("th", { class: c.num ? "num" : null, scope: "col" },
    c.unit === undefined ? c.label : `${c.label} (${c.unit || "–"})`)));
  const body = rows.map((r) => el("tr", {}, columns.map((c) => {
    const raw = c.value ? c.value(r) : r[c.key];
    const shown = c.format ? c.format(raw, r) : fmt(raw);
    const td = el("td", { class: c.num ? "num" : null }, shown);
    if (raw !== undefined && raw !== null && typeof raw !== "object") td.dataset.value = String(raw);
    return td;
  })));
  const table = el("table", { class: "data", "data-csv-name": csvName }, el("thead", {}, head), el("tbody", {}, body));
  const holder = el("div", {}, table);
  enhanceTable(table);
  return holder;
}

document.addEventListener("DOMContentLoaded", () => enhanceTables());
if (document.readyState !== "loading") enhanceTables();
