// Any result as tables: lists of objects become tables, objects of scalars become key/value
// tables, nested objects get their own heading. Used for kinds without their own renderer and
// for the parts of a result a renderer does not draw.

import { el } from "../api.js";
import { renderTable } from "../tables.js";

const isScalar = (v) => v === null || ["string", "number", "boolean"].includes(typeof v);

function unitFromKey(key) {
  if (/_hz$/.test(key)) return "Hz";
  if (/_s$/.test(key)) return "s";
  if (/_m$/.test(key)) return "m";
  if (/_percent$|_pct$/.test(key)) return "%";
  return undefined;
}

export function renderGeneric(container, value, { name = "result", depth = 0 } = {}) {
  if (value === null || value === undefined) { container.append(el("p", { class: "muted" }, "No result.")); return; }
  if (isScalar(value)) { container.append(el("p", {}, String(value))); return; }
  if (Array.isArray(value)) {
    if (value.every(isScalar)) { container.append(el("p", { class: "mono" }, value.join(", "))); return; }
    if (value.every((v) => v && typeof v === "object" && !Array.isArray(v))) {
      const keys = [...new Set(value.flatMap((v) => Object.keys(v)))].filter((k) => value.every((v) => isScalar(v[k]) || v[k] === undefined));
      container.append(renderTable(keys.map((k) => ({ key: k, label: k, unit: unitFromKey(k), num: typeof value[0][k] === "number" })), value, { csvName: name }));
      return;
    }
    container.append(el("pre", { class: "json" }, JSON.stringify(value, null, 2)));
    return;
  }
  const scalars = Object.entries(value).filter(([, v]) => isScalar(v) || (Array.isArray(v) && v.every(isScalar) && v.length <= 12));
  if (scalars.length) {
    container.append(renderTable([{ key: "k", label: "Quantity" }, { key: "v", label: "Value", num: true }],
      scalars.map(([k, v]) => ({ k, v: Array.isArray(v) ? v.join(", ") : v })), { csvName: name }));
  }
  for (const [k, v] of Object.entries(value)) {
    if (scalars.some(([s]) => s === k)) continue;
    const block = el("div", { class: "result-block" }, el(depth ? "h4" : "h3", {}, k));
    renderGeneric(block, v, { name: `${name}-${k}`, depth: depth + 1 });
    container.append(block);
  }
}
