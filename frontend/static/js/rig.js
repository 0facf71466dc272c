// Rig page: parameter form (PATCH makes a new revision), revision diff, modes table with the
// animated mode shape, and the frequency sweeps over Z_g and X_g for both models (server-built views).

import { api, ApiError, el, showError } from "./api.js";
import { fmt, renderTable } from "./tables.js";
import { config, whenPlotly } from "./theme.js";
import { renderViews } from "./views.js";

const rig = JSON.parse(document.getElementById("rig-data").textContent);
const MODEL_LABEL = { paper: "paper 5-DOF DCG model", two_dof: "normal 2-DOF model" };

// ---------- parameters ----------
const form = document.getElementById("rig-form");
form.addEventListener("submit", async (e) => {
  e.preventDefault();
  const errBox = document.getElementById("rig-error");
  const stat = document.getElementById("rig-status");
  errBox.hidden = true;
  form.querySelectorAll(".field-error").forEach((n) => { n.textContent = ""; });
  form.querySelectorAll("[aria-invalid]").forEach((n) => n.removeAttribute("aria-invalid"));
  const changed = {};
  let bad = false;
  for (const input of form.querySelectorAll(".param input")) {
    if (input.validity.badInput) { fieldError(input.name, "must be a number"); bad = true; continue; }
    const raw = input.value.trim();
    if (raw === input.dataset.initial) continue;
    if (raw === "") {
      if (input.required) { fieldError(input.name, "is required"); bad = true; } else changed[input.name] = null;
      continue;
    }
    const v = Number(raw);
    if (!Number.isFinite(v)) { fieldError(input.name, "must be a number"); bad = true; continue; }
    changed[input.name] = v;
  }
  if (bad) return;
  if (!Object.keys(changed).length) { stat.textContent = "nothing changed"; return; }
  stat.textContent = "saving…";
  try {
    const out = await api(`rigs/${rig.id}`, { method: "PATCH", body: { parameters: changed, note: document.getElementById("rig-note").value.trim() } });
    stat.textContent = `saved as revision ${out.revision}`; stat.className = "status ok";
    for (const input of form.querySelectorAll(".param input")) {
      const v = out.parameters[input.name];
      input.value = input.dataset.initial = v ?? "";
    }
    rig.revision = out.revision; rig.parameters = out.parameters;
    loadRevisions(); loadModes(); loadSweeps();
  } catch (err) {
    stat.textContent = "";
    if (err instanceof ApiError && err.errors.length) err.errors.forEach((x) => fieldError(x.field, x.message));
    showError(errBox, err);
  }
});

function fieldError(name, message) {
  const slot = document.getElementById(`e-${name}`);
  const input = document.getElementById(`p-${name}`);
  if (slot) slot.textContent = message;
  if (input) { input.setAttribute("aria-invalid", "true"); }
}

// ---------- revisions ----------
let revisions = [];
function flatten(obj, prefix = "", out = {}) {
  for (const [k, v] of Object.entries(obj || {})) {
    const key = prefix ? `${prefix}.${k}` : k;
    if (v && typeof v === "object" && !Array.isArray(v)) flatten(v, key, out); else out[key] = v;
  }
  return out;
}

async function loadRevisions() {
  const box = document.getElementById("revisions");
  try {
    revisions = await api(`rigs/${rig.id}/revisions`);
    box.replaceChildren(renderTable([
      { key: "revision", label: "Revision", num: true },
      { key: "created_at", label: "Saved (UTC)", format: (v) => v.slice(0, 16).replace("T", " ") },
      { key: "note", label: "Note", format: (v) => v || "–" },
    ], revisions, { csvName: `rig-${rig.id}-revisions` }));
    const a = document.getElementById("rev-a"), b = document.getElementById("rev-b");
    for (const sel of [a, b]) sel.replaceChildren(...revisions.map((r) => el("option", { value: r.revision }, `revision ${r.revision}`)));
    b.value = revisions[0].revision;
    a.value = revisions[Math.min(1, revisions.length - 1)].revision;
    showDiff();
  } catch (err) { box.replaceChildren(el("p", { class: "error" }, err.text || String(err))); }
}

const schemaUnits = {};
document.querySelectorAll(".param").forEach((p) => { schemaUnits[p.dataset.name] = p.querySelector(".unit").textContent; });

function showDiff() {
  const box = document.getElementById("rev-diff");
  const ra = revisions.find((r) => String(r.revision) === document.getElementById("rev-a").value);
  const rb = revisions.find((r) => String(r.revision) === document.getElementById("rev-b").value);
  if (!ra || !rb) return;
  if (ra === rb) { box.replaceChildren(el("p", { class: "muted" }, "Pick two different revisions to see what changed.")); return; }
  const fa = flatten(ra.parameters), fb = flatten(rb.parameters);
  const keys = [...new Set([...Object.keys(fa), ...Object.keys(fb)])].filter((k) => JSON.stringify(fa[k]) !== JSON.stringify(fb[k])).sort();
  const rows = keys.map((k) => ({ name: k, unit: schemaUnits[k] ?? "", a: fa[k], b: fb[k],
    change: typeof fa[k] === "number" && typeof fb[k] === "number" && fa[k] !== 0 ? (100 * (fb[k] - fa[k])) / Math.abs(fa[k]) : null }));
  box.replaceChildren(renderTable([
    { key: "name", label: "Parameter", format: (v) => el("span", { class: "mono" }, v) },
    { key: "unit", label: "Unit", format: (v) => v || "–" },
    { key: "a", label: `Revision ${ra.revision}`, num: true },
    { key: "b", label: `Revision ${rb.revision}`, num: true },
    { key: "change", label: "Change", unit: "%", num: true, format: (v) => (v === null ? "–" : `${v > 0 ? "+" : ""}${fmt(v, 3)}`) },
  ], rows, { csvName: `rig-${rig.id}-diff-${ra.revision}-${rb.revision}`, empty: "The parameters of these revisions are identical." }));
}
document.getElementById("rev-a").addEventListener("change", showDiff);
document.getElementById("rev-b").addEventListener("change", showDiff);

// ---------- modes ----------
const modesForm = document.getElementById("modes-form");
const pick = document.getElementById("mode-pick");
function modesQuery() {
  const f = modesForm.elements;
  return { model: f.model.value, Z_g: f.Z_g.value.trim(), X_g: f.X_g.value.trim() };
}

async function loadModes() {
  const box = document.getElementById("modes-table");
  const stat = document.getElementById("modes-status");
  const q = modesQuery();
  box.replaceChildren(el("p", { class: "muted loading" }, "Computing modes…"));
  let modes = null;
  try {
    const res = await api(`rigs/${rig.id}/modes`, { query: q });
    modes = res.modes;
    const blocks = [renderTable([
      { key: "index", label: "Mode", num: true, value: (r) => r.index + 1 },
      { key: "name", label: "Name" },
      { key: "frequency_hz", label: "Frequency", unit: "Hz", num: true, format: (v) => fmt(v, 4) },
    ], modes, { csvName: `rig-${rig.id}-modes-${q.model}` })];
    box.replaceChildren(...blocks);
    if (q.model === "paper") {
      // The Table 3 comparison, built on the server as in a modal_analysis result (one shape, one table).
      const table3 = el("div", { id: "table3" });
      box.append(table3);
      await renderViews(table3, await api(`/rigs/${rig.id}/table3.json`), { name: `rig-${rig.id}` });
    }
    stat.textContent = `${MODEL_LABEL[q.model]}, rig revision ${res.rig_revision ?? rig.revision}`;
  } catch (err) {
    const missing = err instanceof ApiError && err.status === 404 && /Not found/i.test(err.title) && !/rig/i.test(err.detail);
    box.replaceChildren(el("p", { class: missing ? "muted" : "error" },
      missing ? "The modes table is not available on this server yet (GET /api/v1/rigs/{id}/modes)." : err.text || String(err)));
  }
  const n = modes ? modes.length : q.model === "two_dof" ? 2 : 5;
  const previous = pick.value;
  pick.replaceChildren(...Array.from({ length: n }, (_, i) => el("option", { value: i },
    modes ? `${i + 1}: ${modes[i].name}, ${fmt(modes[i].frequency_hz, 4)} Hz` : `mode ${i + 1}`)));
  const firstElastic = modes ? Math.max(0, modes.findIndex((m) => m.frequency_hz > 0)) : Math.min(1, n - 1);
  pick.value = previous && Number(previous) < n ? previous : String(firstElastic);
  drawModeShape();
}

async function drawModeShape() {
  const box = document.getElementById("mode-shape");
  try {
    const [Plotly, fig] = await Promise.all([whenPlotly(), api(`/rigs/${rig.id}/mode-shape.json`, { query: { ...modesQuery(), mode: pick.value } })]);
    Plotly.purge(box);
    await Plotly.newPlot(box, fig.data, { ...fig.layout, height: 520, paper_bgcolor: "#fff" }, config(`rig-${rig.id}-mode-${Number(pick.value) + 1}`));
    await Plotly.addFrames(box, fig.frames);
  } catch (err) { box.replaceChildren(el("p", { class: "error" }, `Mode shape: ${err.text || err.message || err}`)); }
}
pick.addEventListener("change", drawModeShape);
modesForm.addEventListener("submit", (e) => { e.preventDefault(); loadModes(); });

// ---------- sweeps ----------
// Built on the server (ddfs/pages/figures/rig_sweeps.py): both models over Z_g and X_g, a group
// per value of the other coordinate, each measured mode only in the group of its own.
async function loadSweeps() {
  const stat = document.getElementById("sweeps-status");
  const box = document.getElementById("sweep-views");
  stat.textContent = "computing…";
  try {
    const views = await api(`/rigs/${rig.id}/sweeps.json`);
    box.replaceChildren();
    await renderViews(box, views, { name: `rig-${rig.id}-sweep` });
    box.dataset.state = "drawn";
    stat.textContent = `rig revision ${rig.revision}, modes tracked by MAC`;
  } catch (err) {
    stat.textContent = "";
    box.replaceChildren(el("p", { class: "error" }, `Sweep: ${err.text || err.message || err}`));
  }
}

loadRevisions();
loadModes();
loadSweeps();
