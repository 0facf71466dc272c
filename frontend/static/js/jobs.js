// Jobs page: one form per job kind, generated from its params schema (JSON Schema), and the
// filtered history of jobs.

import { api, ApiError, el, showError } from "./api.js";
import { engineMissing, jobsTable, showEngineMissing, TERMINAL, when } from "./jobs_common.js";
import { renderTable } from "./tables.js";

const rigs = JSON.parse(document.getElementById("rigs-data").textContent);
const PAGE = 25;
const REFRESH_MS = 3000;
let kinds = [];
let current = null;

/** The unit of a parameter, as its schema declares it ("unit", from json_schema_extra on the
 * server); null when the parameter is not a quantity. */
export function unitOf(prop) {
  return prop.unit ?? null;
}

/** JSON Schema type, looking through the anyOf [{type: T}, {type: "null"}] pydantic writes for optionals. */
function typeOf(prop) {
  if (prop.type) return { type: prop.type, nullable: false, items: prop.items };
  const alts = (prop.anyOf || prop.oneOf || []).filter((a) => a.type !== "null");
  const nullable = (prop.anyOf || prop.oneOf || []).some((a) => a.type === "null");
  return alts.length ? { type: alts[0].type, nullable, items: alts[0].items, enum: alts[0].enum } : { type: "string", nullable };
}

function labelOf(name, prop) {
  // pydantic's automatic title ("Z G" for Z_g) says less than the name itself
  const auto = prop.title && prop.title.toLowerCase() === name.replace(/_/g, " ").toLowerCase();
  return !prop.title || auto ? name : prop.title;
}

function paramInput(name, prop, required) {
  const id = `param-${name}`;
  const unit = unitOf(prop);
  const t = typeOf(prop);
  const label = labelOf(name, prop); // the unit is shown once, beside the input
  const placeholder = prop.default === null ? "default" : undefined;
  let input;
  const choices = prop.enum || t.enum;
  if (Array.isArray(choices)) {
    input = el("select", { id, name }, choices.map((v) => el("option", { value: v, selected: v === prop.default }, String(v))));
  } else if (t.type === "boolean") {
    input = el("input", { id, name, type: "checkbox", checked: Boolean(prop.default) });
  } else if (t.type === "number" || t.type === "integer") {
    input = el("input", { id, name, type: "number", step: t.type === "integer" ? "1" : "any", inputmode: "decimal",
      value: prop.default ?? "", min: prop.minimum, max: prop.maximum, required, placeholder });
  } else if (t.type === "array") {
    input = el("input", { id, name, value: Array.isArray(prop.default) ? prop.default.join(", ") : "", placeholder: "comma-separated", "data-array": t.items?.type || "string" });
  } else {
    input = el("input", { id, name, value: prop.default ?? "", required, placeholder });
  }
  input.dataset.type = t.type || "string";
  input.setAttribute("aria-describedby", `${id}-help ${id}-error`);
  return el("div", { class: "param", "data-name": name },
    el("label", { for: id }, el("span", { class: "mono" }, label), required ? el("abbr", { title: "required" }, "*") : null),
    input, el("span", { class: "unit" }, unit || ""),
    el("small", { id: `${id}-help`, class: "muted" }, prop.description || ""),
    el("small", { id: `${id}-error`, class: "field-error", role: "alert" }));
}

const PICKER_LIMIT = 200; // datasets listed per input kind in a job form

async function datasetPicker(kind) {
  const box = el("fieldset", { class: "dataset-picker" }, el("legend", {}, `Input datasets (${kind.input_kinds.join(", ")})`));
  const items = [];
  let total = 0;
  for (const k of kind.input_kinds) {
    try {
      const page = await api("datasets", { query: { kind: k, limit: PICKER_LIMIT } });
      items.push(...page.items);
      total += page.total;
    } catch (err) { box.append(el("p", { class: "error" }, err.text)); }
  }
  // The newest come first; say when older ones are not listed (they stay reachable by id).
  if (total > items.length) box.append(el("p", { class: "hint" }, `Showing the newest ${items.length} of ${total}; filter or tag datasets on the Datasets page to find older ones.`));
  const range = kind.max_datasets == null ? `at least ${kind.min_datasets}` : kind.min_datasets === kind.max_datasets ? `exactly ${kind.min_datasets}` : `${kind.min_datasets} to ${kind.max_datasets}`;
  box.append(el("p", { class: "hint" }, `Pick ${range}.`));
  if (!items.length) {
    box.append(el("p", { class: "muted" }, `No ${kind.input_kinds.join(" or ")} datasets yet: upload one on the `, el("a", { href: "/datasets#upload" }, "Datasets page"), "."));
    return box;
  }
  const single = kind.max_datasets === 1;
  const filter = el("input", { type: "search", id: "dataset-filter", placeholder: "name, id, kind, tag, Z_g…", autocomplete: "off", "aria-controls": "dataset-pick-table" });
  box.append(el("label", { class: "picker-filter", for: "dataset-filter" }, "Filter ", filter));
  const table = renderTable([
    { key: "pick", label: "Use", value: () => undefined,
      format: (_, d) => el("input", { type: single ? "radio" : "checkbox", name: "dataset_ids", value: d.id, "aria-label": `use dataset ${d.id} ${d.name}` }) },
    { key: "id", label: "Id", num: true },
    { key: "name", label: "Name", format: (v, d) => el("a", { href: `/datasets/${d.id}`, target: "_blank" }, v) },
    { key: "kind", label: "Kind", format: (v) => el("span", { class: "kind" }, v) },
    { key: "Z_g", label: "Z_g", unit: "m", num: true, value: (d) => d.meta.Z_g },
    { key: "X_g", label: "X_g", unit: "m", num: true, value: (d) => d.meta.X_g },
    { key: "rig_id", label: "Rig", value: (d) => d.rig_id, format: (v) => (v == null ? "–" : `rig ${v}`) },
    { key: "created_at", label: "Created (UTC)", format: when },
  ], items, { csvName: "job-inputs" });
  table.classList.add("pick-table");
  table.querySelector("table").id = "dataset-pick-table";
  const rows = [...table.querySelectorAll("tbody tr")];
  rows.forEach((row, i) => { row.dataset.search = [items[i].id, items[i].name, items[i].kind, ...items[i].tags, items[i].meta.Z_g, items[i].meta.X_g].join(" ").toLowerCase(); });
  filter.addEventListener("input", () => {
    const words = filter.value.toLowerCase().split(/\s+/).filter(Boolean);
    // A checked dataset stays visible: hiding it would hide what the job will run on.
    for (const row of rows) row.hidden = !row.querySelector("input").checked && !words.every((w) => row.dataset.search.includes(w));
  });
  table.addEventListener("change", () => followDatasetsRig(items));
  box.append(table);
  box.append(el("small", { id: "param-dataset_ids-error", class: "field-error", role: "alert" }));
  return box;
}

/** When every picked dataset belongs to one rig, the rig field follows it (the server does the
 * same for kinds without a rig field). */
function followDatasetsRig(items) {
  const sel = document.getElementById("param-rig_id");
  if (!sel) return;
  const picked = [...document.querySelectorAll('input[name="dataset_ids"]:checked')].map((i) => items.find((d) => d.id === Number(i.value)));
  const rigIds = [...new Set(picked.map((d) => d.rig_id))];
  const only = rigIds.length === 1 ? rigIds[0] : null;
  if (only != null && [...sel.options].some((o) => Number(o.value) === only)) sel.value = String(only);
}

async function selectKind(name) {
  current = kinds.find((k) => k.name === name);
  document.querySelectorAll("#job-kinds button").forEach((b) => b.setAttribute("aria-pressed", String(b.dataset.kind === name)));
  const form = document.getElementById("job-form");
  form.hidden = false;
  document.getElementById("job-error").hidden = true;
  document.getElementById("job-description").textContent = current.description || "";
  const rigBox = document.getElementById("job-rig");
  rigBox.replaceChildren();
  if (current.needs_rig) {
    const sel = el("select", { id: "param-rig_id", name: "rig_id", required: true }, rigs.map((r) => el("option", { value: r.id }, r.name)));
    rigBox.append(el("label", { for: "param-rig_id" }, "Rig", sel), el("small", { id: "param-rig_id-error", class: "field-error", role: "alert" }));
    if (!rigs.length) rigBox.append(el("p", { class: "muted" }, "No rigs yet: add one on the ", el("a", { href: "/" }, "overview"), "."));
  }
  const dsBox = document.getElementById("job-datasets");
  dsBox.replaceChildren();
  if (current.input_kinds && current.input_kinds.length && (current.max_datasets ?? 1) > 0) dsBox.append(await datasetPicker(current));
  const params = document.getElementById("job-params");
  params.replaceChildren(el("legend", {}, "Parameters"));
  const schema = current.params_schema || {};
  const required = new Set(schema.required || []);
  const props = Object.entries(schema.properties || {});
  if (!props.length) params.append(el("p", { class: "muted" }, "This job has no parameters."));
  for (const [pname, prop] of props) params.append(paramInput(pname, prop, required.has(pname)));
}

function collect(form) {
  const body = { kind: current.name, dataset_ids: [], params: {} };
  const rigSel = form.elements.rig_id;
  if (rigSel && rigSel.value) body.rig_id = Number(rigSel.value);
  form.querySelectorAll('input[name="dataset_ids"]:checked').forEach((i) => body.dataset_ids.push(Number(i.value)));
  for (const input of document.getElementById("job-params").querySelectorAll("input, select")) {
    const t = input.dataset.type;
    if (t === "boolean") { body.params[input.name] = input.checked; continue; }
    const raw = input.value.trim();
    if (raw === "") continue;  // the server applies the schema default
    if (t === "number" || t === "integer") body.params[input.name] = Number(raw);
    else if (t === "array") body.params[input.name] = raw.split(",").map((s) => s.trim()).filter(Boolean).map((s) => (input.dataset.array === "number" || input.dataset.array === "integer" ? Number(s) : s));
    else body.params[input.name] = raw;
  }
  return body;
}

document.getElementById("job-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const form = e.currentTarget;
  const errBox = document.getElementById("job-error");
  errBox.hidden = true;
  form.querySelectorAll(".field-error").forEach((n) => { n.textContent = ""; });
  const submit = document.getElementById("job-submit");
  submit.disabled = true;
  document.getElementById("job-status").textContent = "submitting…";
  try {
    const job = await api("jobs", { method: "POST", body: collect(form) });
    window.location.href = `/jobs/${job.id}`;
  } catch (err) {
    submit.disabled = false;
    document.getElementById("job-status").textContent = "";
    if (err instanceof ApiError) for (const x of err.errors) {
      const field = String(x.field).replace(/^(body\.)?(params\.)?/, "");
      const slot = document.getElementById(`param-${field}-error`);
      if (slot) slot.textContent = x.message;
    }
    showError(errBox, err);
  }
});

// ---------- history ----------
const filters = document.getElementById("job-filters");
let offset = 0, refresh = null;
async function loadHistory() {
  const box = document.getElementById("jobs-table");
  const q = Object.fromEntries([...new FormData(filters)].filter(([, v]) => v !== ""));
  try {
    const page = await api("jobs", { query: { ...q, limit: PAGE, offset } });
    document.getElementById("jobs-total").textContent = page.total;
    box.replaceChildren(jobsTable(page.items, { csvName: "jobs", empty: Object.keys(q).length ? "No job matches these filters." : "No jobs yet: start one above." }));
    const nav = document.getElementById("jobs-pager");
    nav.replaceChildren();
    if (page.total > page.limit) {
      const prev = el("button", { type: "button", class: "btn", disabled: offset === 0 }, "← Previous");
      const next = el("button", { type: "button", class: "btn", disabled: offset + PAGE >= page.total }, "Next →");
      prev.addEventListener("click", () => { offset = Math.max(0, offset - PAGE); loadHistory(); });
      next.addEventListener("click", () => { offset += PAGE; loadHistory(); });
      nav.append(prev, `${offset + 1}–${Math.min(offset + PAGE, page.total)} of ${page.total}`, next);
    }
    clearTimeout(refresh);
    if (page.items.some((j) => !TERMINAL.has(j.status))) refresh = setTimeout(loadHistory, REFRESH_MS);
  } catch (err) {
    box.replaceChildren(el("p", { class: engineMissing(err) ? "muted" : "error" }, engineMissing(err) ? "No job history: the job engine is not available." : err.text));
  }
}
filters.addEventListener("submit", (e) => { e.preventDefault(); offset = 0; loadHistory(); });
filters.addEventListener("reset", () => setTimeout(() => { offset = 0; loadHistory(); }));

async function main() {
  const tabs = document.getElementById("job-kinds");
  try {
    kinds = await api("jobs/kinds");
  } catch (err) {
    tabs.replaceChildren();
    if (engineMissing(err)) { showEngineMissing(err); document.getElementById("new-job").hidden = true; }
    else tabs.append(el("p", { class: "error" }, err.text));
    loadHistory();
    return;
  }
  tabs.replaceChildren(...kinds.map((k) => {
    const b = el("button", { type: "button", class: "btn", "aria-pressed": "false", "data-kind": k.name, title: k.description || "" }, k.title || k.name);
    b.addEventListener("click", () => selectKind(k.name));
    return b;
  }));
  document.getElementById("filter-kind").append(...kinds.map((k) => el("option", { value: k.name }, k.title || k.name)));
  const wanted = new URLSearchParams(window.location.search).get("kind");
  if (kinds.length) await selectKind(kinds.some((k) => k.name === wanted) ? wanted : kinds[0].name);
  loadHistory();
}
main();
