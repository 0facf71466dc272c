// Rig page: the frequency sweeps over Z_g and X_g for both models, the modes table (with Table
// 3's comparison) and the animated mode shape, the parameter form (PATCH makes a new revision),
// the rename form and the revision diff. Every figure and table is built on the server (views);
// this draws them and sends the forms.

import { api, ApiError, el, showError } from "./api.js";
import { renderTable } from "./tables.js";
import { config } from "./theme.js";
import { renderViews } from "./views.js";

const rig = JSON.parse(document.getElementById("rig-data").textContent);
const MODEL_LABEL = { paper: "5-DOF DCG model of the paper", two_dof: "normal 2-DOF model" };

// ---------- the full Plotly bundle, for the 3-D mode shape only ----------
// The page draws its first plots with the basic bundle (a quarter of the size); the full one is
// asked for once they are drawn, so that it does not hold up the first plot of a cold visit.
let fullPlotly = null;
function whenFullPlotly() {
  if (fullPlotly) return fullPlotly;
  fullPlotly = new Promise((resolve, reject) => {
    const script = el("script", { src: rig.plotly_full });
    script.addEventListener("load", () => resolve(window.Plotly));
    script.addEventListener("error", () => reject(new Error(`Plotly.js did not load from ${rig.plotly_full}`)));
    document.head.append(script);
  });
  return fullPlotly;
}

// ---------- rename ----------
const renameForm = document.getElementById("rename-form");
renameForm?.addEventListener("submit", async (e) => {
  e.preventDefault();
  const stat = document.getElementById("rename-status");
  const errBox = document.getElementById("rename-error");
  errBox.hidden = true;
  const name = renameForm.elements.name.value.trim();
  if (!name) { stat.textContent = "a rig needs a name"; return; }
  stat.textContent = "renaming…"; stat.className = "status";
  try {
    const out = await api(`rigs/${rig.id}`, { method: "PATCH", body: { name } });
    document.getElementById("rig-name").textContent = out.name;
    document.title = `Rig ${out.name} · DDFS Lab`;
    stat.textContent = "renamed"; stat.className = "status ok";
  } catch (err) { stat.textContent = ""; showError(errBox, err); }
});

// ---------- parameters ----------
const form = document.getElementById("rig-form");
const canWrite = Boolean(document.getElementById("rig-note"));
form.addEventListener("submit", async (e) => {
  e.preventDefault();
  if (!canWrite) return;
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
async function loadRevisions() {
  const box = document.getElementById("revisions");
  try {
    const revisions = await api(`rigs/${rig.id}/revisions`);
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

/** What changed between the two picked revisions, with the change in %: a table the server built. */
async function showDiff() {
  const box = document.getElementById("rev-diff");
  const a = document.getElementById("rev-a").value, b = document.getElementById("rev-b").value;
  if (!a || !b) return;
  try {
    const views = await api(`/rigs/${rig.id}/revisions/diff.json`, { query: { a, b } });
    box.replaceChildren();
    await renderViews(box, views, { name: `rig-${rig.id}-diff-${a}-${b}` });
  } catch (err) { box.replaceChildren(el("p", { class: "error" }, err.text || String(err))); }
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
  let rows = null;
  try {
    const views = await api(`/rigs/${rig.id}/modes.json`, { query: q });
    box.replaceChildren();
    await renderViews(box, views, { name: `rig-${rig.id}-modes-${q.model}` });
    rows = views.tables.find((t) => t.id === "modes").rows;
    stat.textContent = MODEL_LABEL[q.model];
  } catch (err) {
    box.replaceChildren(el("p", { class: "error" }, err.text || String(err)));
  }
  // the picker's labels are the table's cells as the server wrote them
  const n = rows ? rows.length : q.model === "two_dof" ? 2 : 5;
  const previous = pick.value;
  pick.replaceChildren(...Array.from({ length: n }, (_, i) => el("option", { value: i },
    rows ? `${i + 1}: ${rows[i].name}, ${rows[i].frequency_hz.text} Hz` : `mode ${i + 1}`)));
  const firstElastic = rows ? Math.max(0, rows.findIndex((r) => r.frequency_hz.value > 0)) : Math.min(1, n - 1);
  pick.value = previous && Number(previous) < n ? previous : String(firstElastic);
  return drawModeShape;
}

async function drawModeShape() {
  const box = document.getElementById("mode-shape");
  try {
    const [Plotly, fig] = await Promise.all([whenFullPlotly(), api(`/rigs/${rig.id}/mode-shape.json`, { query: { ...modesQuery(), mode: pick.value } })]);
    Plotly.purge(box);
    await Plotly.newPlot(box, fig.data, { ...fig.layout, height: 520, paper_bgcolor: "#fff" }, config(`rig-${rig.id}-mode-${Number(pick.value) + 1}`));
    await Plotly.addFrames(box, fig.frames);
  } catch (err) { box.replaceChildren(el("p", { class: "error" }, `Mode shape: ${err.text || err.message || err}`)); }
}
pick.addEventListener("change", drawModeShape);
modesForm.addEventListener("submit", async (e) => { e.preventDefault(); (await loadModes())(); });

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

// The sweeps and the modes table first (basic bundle); the 3-D mode shape once they are drawn.
Promise.all([loadSweeps(), loadModes()]).then(([, draw]) => draw());
loadRevisions();
