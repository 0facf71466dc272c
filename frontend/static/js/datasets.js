// Datasets page: drag-and-drop upload with a progress bar and a preview per file, and the
// filtered, paged table of stored datasets.
//
// The server is the only parser (CSV dialects, text exports, TDMS, UFF, LVM, MATLAB...). A file
// dropped with the kind left to "propose from each file" first gets its import step
// (import_step.js): the server's proposal for its first MiB, every import setting a field, the
// first lines beside what would be stored; the user confirms or changes it, then uploads. A file
// dropped with a kind chosen is uploaded as the server proposes it. Once stored, its preview
// shows what the server parsed (format, channels, units, lengths, first rows, warnings) with
// Keep or Discard. Discard deletes the dataset (DELETE /api/v1/datasets/{id}); nothing else can
// have used it yet.

import { api, el, uploadWithProgress } from "./api.js";
import { channelsCell } from "./channel_list.js";
import { importStep } from "./import_step.js";
import { clearMeta, metaFields, readMeta } from "./meta_fields.js";
import { fmt, renderTable } from "./tables.js";

const PAGE = 25;
const PREVIEW_ROWS = 5;
const kinds = Object.fromEntries(JSON.parse(document.getElementById("kinds-data").textContent).map((k) => [k.name, k]));

// ---------- upload ----------
const drop = document.getElementById("dropzone");
const input = document.getElementById("upload-input");
const list = document.getElementById("upload-list");
const kindSelect = document.getElementById("upload-kind");
const recipeSelect = document.getElementById("upload-recipe");

/** The recipes in the upload form's select (after a save too); a recipe's kind is proposed with it. */
async function loadRecipes() {
  try {
    const { items } = await api("recipes", { query: { limit: 500 } });
    const chosen = recipeSelect.value;
    recipeSelect.replaceChildren(el("option", { value: "" }, "— none —"),
      ...items.map((r) => el("option", { value: r.name, selected: r.name === chosen, title: r.description || null },
        `${r.name}${r.kind ? ` (${r.kind})` : ""}, rev. ${r.revision}`)));
  } catch (err) {
    recipeSelect.title = `recipes could not be loaded: ${err.text || err.message}`;
  }
}
document.addEventListener("recipes-changed", loadRecipes);
loadRecipes();

function showKindHint() {
  const k = kinds[kindSelect.value];
  if (!k) { document.getElementById("kind-hint").textContent = "The kind and the import settings are proposed from each file (UFF function type, the columns of a CSV, TDMS or LVM file); you see the file and what will be stored, and confirm or change them before the upload."; return; }
  const cols = k.required.map((c) => `${c} (${k.columns[c].unit || "–"})`).join(", ");
  document.getElementById("kind-hint").textContent = `${k.description} Required columns: ${cols}${k.extra_channels ? `; plus ${k.extra_channels}` : ""}.`;
}
kindSelect.addEventListener("change", showKindHint);
showKindHint();

drop.addEventListener("click", () => input.click());
drop.addEventListener("keydown", (e) => { if (e.key === "Enter" || e.key === " ") { e.preventDefault(); input.click(); } });
drop.addEventListener("dragover", (e) => { e.preventDefault(); drop.classList.add("over"); });
drop.addEventListener("dragleave", () => drop.classList.remove("over"));
drop.addEventListener("drop", (e) => {
  e.preventDefault();
  drop.classList.remove("over");
  uploadAll([...(e.dataTransfer?.files || [])]);
});
input.addEventListener("change", () => { uploadAll([...input.files]); input.value = ""; });

function formFields() {
  const form = document.getElementById("upload-form");
  const meta = readMeta(form); // throws, naming the field, on a number the browser cannot read
  return { kind: kindSelect.value, rig_id: document.getElementById("upload-rig").value, tags: document.getElementById("upload-tags").value.trim(),
    recipe: recipeSelect.value, meta };
}

async function uploadAll(files) {
  let fields;
  try {
    fields = formFields();
  } catch (err) {
    list.prepend(el("li", { class: "error", role: "alert" }, err.message));
    return;
  }
  // Z_g, X_g, inputs and outputs belong to these files: the next drop is another configuration.
  clearMeta(document.getElementById("upload-form"));
  // One at a time: the server parses each file fully; parallel uploads would only compete for it.
  const t0 = performance.now();
  // Each file's import step asks for its proposal at once; the uploads then go one at a time.
  const steps = files.map((file) => (fields.kind ? null : stepFor(file, fields, t0)));
  for (const [i, file] of files.entries()) {
    if (fields.kind) await uploadOne(file, fields, newItem(file, fields.kind));
    else await steps[i];
  }
  loadTable();
}

function sizeText(n) { return n >= 1048576 ? `${(n / 1048576).toFixed(1)} MiB` : n >= 1024 ? `${(n / 1024).toFixed(1)} KiB` : `${n} B`; }

function newItem(file, kindText) {
  const state = el("span", { class: "status" }, "");
  const item = el("li", { class: "upload-item", "data-state": "uploading", "data-file": file.name },
    el("div", { class: "head" }, el("span", { class: "name" }, file.name), el("span", { class: "muted kind-note" }, `${sizeText(file.size)} · ${kindText}`), state),
    el("div", { class: "body" }));
  list.prepend(item);
  return item;
}

/** The file's import step (import_step.js); the upload waits for the user. */
function stepFor(file, fields, t0) {
  const item = newItem(file, "import settings to confirm");
  item.dataset.state = "proposing";
  return importStep({
    file, item, kinds, recipe: fields.recipe, t0,
    upload: (chosen) => {
      item.querySelector(".kind-note").textContent = `${sizeText(file.size)} · ${chosen.kind}`;
      return uploadOne(file, { ...fields, ...chosen }, item);
    },
    remove: () => item.remove(),
  });
}

async function uploadOne(file, fields, item) {
  item.dataset.state = "uploading";
  const bar = el("progress", { max: "1", value: "0", "aria-label": `Upload progress of ${file.name}` });
  const state = item.querySelector(".head .status");
  state.textContent = "uploading…";
  const body = item.querySelector(".body");
  body.replaceChildren(bar);
  const form = new FormData();
  form.append("file", file, file.name);
  form.append("kind", fields.kind);
  if (fields.rig_id) form.append("rig_id", fields.rig_id);
  if (fields.tags) form.append("tags", fields.tags);
  if (Object.keys(fields.meta).length) form.append("meta", JSON.stringify(fields.meta));
  // First try: refused (nothing stored) when these bytes are stored already, so the person is told and asked.
  form.append("duplicate", fields.duplicate || "refuse");
  if (fields.recipe) form.append("recipe", fields.recipe);
  if (fields.settings && Object.keys(fields.settings).length) form.append("settings", JSON.stringify(fields.settings));
  try {
    const ds = await uploadWithProgress("/api/v1/datasets", form, (f) => {
      bar.value = f;
      state.textContent = f < 1 ? `uploading ${Math.round(f * 100)} %` : "parsing…";
    });
    bar.value = 1;
    item.dataset.state = "preview";
    item.dataset.datasetId = ds.id;
    state.textContent = `parsed as ${ds.format}: ${ds.channels.length} channels, ${ds.n_samples} samples`;
    body.replaceChildren(await preview(ds, item, state));
  } catch (err) {
    const same = err.status === 409 ? err.errors.filter((e) => e.dataset_id) : [];
    if (same.length) { askDuplicate(file, fields, item, same); return; }
    item.dataset.state = "rejected";
    state.textContent = "rejected";
    body.replaceChildren(el("p", { class: "error", role: "alert" }, err.text || String(err)));
  }
}

/** The file's bytes are stored already (the same sha256): say where, and store it again only if asked. */
function askDuplicate(file, fields, item, same) {
  item.dataset.state = "duplicate";
  item.querySelector(".head .status").textContent = "already stored";
  const links = same.map((d, i) => [i ? ", " : "", el("a", { href: `/datasets/${d.dataset_id}` }, `dataset ${d.dataset_id}`), ` (${d.name}, ${d.kind})`]);
  const again = el("button", { type: "button", class: "btn btn-primary upload-again" }, "Upload it again");
  const drop = el("button", { type: "button", class: "btn btn-quiet" }, "Remove");
  again.addEventListener("click", () => uploadOne(file, { ...fields, duplicate: "store" }, item).then(loadTable));
  drop.addEventListener("click", () => item.remove());
  item.querySelector(".body").replaceChildren(el("div", { class: "notice duplicate-note", role: "status" },
    el("p", {}, "This file is already stored as ", links, ". Nothing was stored."), again, drop));
}

/** Z_g, X_g, inputs and outputs of a just-uploaded dataset, saved through PATCH: the place to act
 * on a "meta.inputs not given" warning before keeping the file. */
function metaEditor(ds) {
  const fields = metaFields(ds.meta, ds.channels, `pv-${ds.id}`);
  const status = el("span", { class: "status" });
  const save = el("button", { type: "button", class: "btn" }, "Save metadata");
  save.addEventListener("click", async () => {
    try {
      const updated = await api(`datasets/${ds.id}`, { method: "PATCH", body: { meta: readMeta(fields, { clearing: true }) } });
      ds.meta = updated.meta;
      status.textContent = "saved"; status.className = "status ok";
    } catch (err) { status.textContent = err.text || err.message; status.className = "status error"; }
  });
  return el("div", { class: "meta-editor" }, el("h3", {}, "Configuration"), fields, el("div", { class: "row" }, save, status));
}

async function preview(ds, item, state) {
  const box = el("div", { class: "preview" });
  const channelTable = renderTable([
    { key: "name", label: "Channel" }, { key: "unit", label: "Unit", format: (v) => v || "–" },
    { key: "length", label: "Length", unit: "samples", num: true },
    { key: "minimum", label: "Minimum", num: true }, { key: "maximum", label: "Maximum", num: true },
  ], ds.channels, { csvName: `preview-${ds.id}-channels` });
  box.append(channelTable);
  try {
    const data = await api(`datasets/${ds.id}/data`, { query: { start: 0, stop: Math.min(PREVIEW_ROWS, ds.n_samples) } });
    const names = Object.keys(data.channels);
    const rows = Array.from({ length: data.stop - data.start }, (_, i) => Object.fromEntries(names.map((n) => [n, data.channels[n][i]])));
    box.append(el("h3", {}, `First ${rows.length} rows`),
      renderTable(names.map((n) => ({ key: n, label: n, unit: data.units[n] ?? "", num: true })), rows, { csvName: `preview-${ds.id}-rows` }));
  } catch (err) {
    box.append(el("p", { class: "error" }, `Could not read the first rows: ${err.text || err}`));
  }
  if (ds.warnings.length) box.append(el("ul", { class: "warnings" }, ds.warnings.map((w) => el("li", {}, w))));
  box.append(metaEditor(ds));
  const keep = el("button", { type: "button", class: "btn btn-primary" }, "Keep");
  const discard = el("button", { type: "button", class: "btn btn-danger" }, "Discard");
  keep.addEventListener("click", () => {
    item.dataset.state = "kept";
    state.replaceChildren("kept as ", el("a", { href: `/datasets/${ds.id}` }, `dataset ${ds.id}`));
    box.replaceChildren();
  });
  discard.addEventListener("click", async () => {
    discard.disabled = keep.disabled = true;
    try {
      await api(`datasets/${ds.id}`, { method: "DELETE" });
      item.dataset.state = "discarded";
      state.textContent = "discarded";
      box.replaceChildren();
      loadTable();
    } catch (err) {
      discard.disabled = keep.disabled = false;
      box.append(el("p", { class: "error" }, err.text || String(err)));
    }
  });
  box.append(el("div", { class: "actions" }, keep, discard));
  return box;
}

// ---------- table ----------
const filters = document.getElementById("filters");
let offset = 0;

function currentFilters() {
  const q = {};
  for (const [k, v] of new FormData(filters)) if (String(v).trim() !== "") q[k] = String(v).trim();
  return q;
}

async function loadTable() {
  const box = document.getElementById("ds-table");
  const q = currentFilters();
  const url = new URL(window.location.href);
  url.search = new URLSearchParams(q).toString();
  history.replaceState(null, "", url.pathname + url.search + url.hash);
  try {
    const page = await api("datasets", { query: { ...q, limit: PAGE, offset } });
    document.getElementById("ds-total").textContent = page.total;
    if (!page.total && !Object.keys(q).length) {
      box.replaceChildren(document.getElementById("no-datasets").content.cloneNode(true));
    } else {
      box.replaceChildren(renderTable([
        { key: "id", label: "Id", num: true },
        { key: "name", label: "Name", format: (v, r) => el("a", { href: `/datasets/${r.id}` }, v) },
        { key: "kind", label: "Kind", format: (v) => el("span", { class: "kind" }, v) },
        { key: "format", label: "Format" },
        { key: "n_samples", label: "Samples", num: true },
        { key: "channels", label: "Channels", value: (r) => r.channels.map((c) => c.name).join(" "), format: (v, r) => channelsCell(r.channels) },
        { key: "Z_g", label: "Z_g", unit: "m", num: true, value: (r) => r.meta.Z_g },
        { key: "X_g", label: "X_g", unit: "m", num: true, value: (r) => r.meta.X_g },
        { key: "rig_id", label: "Rig", format: (v) => (v == null ? "–" : el("a", { href: `/rigs/${v}` }, `rig ${v}`)) },
        { key: "tags", label: "Tags", value: (r) => r.tags.join(" "), format: (v, r) => r.tags.map((t) => el("span", { class: "tag" }, t)) },
        { key: "created_at", label: "Uploaded (UTC)", format: (v) => v.slice(0, 16).replace("T", " ") },
      ], page.items, { csvName: "datasets", empty: "No dataset matches these filters." }));
    }
    pager(page);
  } catch (err) {
    box.replaceChildren(el("p", { class: "error" }, err.text || String(err)));
  }
}

function pager(page) {
  const nav = document.getElementById("ds-pager");
  nav.replaceChildren();
  if (page.total <= page.limit) return;
  const prev = el("button", { type: "button", class: "btn", disabled: page.offset === 0 }, "← Previous");
  const next = el("button", { type: "button", class: "btn", disabled: page.offset + page.limit >= page.total }, "Next →");
  prev.addEventListener("click", () => { offset = Math.max(0, offset - PAGE); loadTable(); });
  next.addEventListener("click", () => { offset += PAGE; loadTable(); });
  nav.append(prev, `${page.offset + 1}–${Math.min(page.offset + page.limit, page.total)} of ${page.total}`, next);
}

filters.addEventListener("submit", (e) => { e.preventDefault(); offset = 0; loadTable(); });
filters.addEventListener("reset", () => setTimeout(() => { offset = 0; loadTable(); }));
for (const [k, v] of new URLSearchParams(window.location.search)) if (filters.elements[k]) filters.elements[k].value = v;
if (window.location.hash === "#upload") drop.focus();
loadTable();
