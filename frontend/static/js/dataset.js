// Dataset page: metadata editing, and the figures the server built for the dataset's kind
// (ddfs/pages/figures/datasets/, embedded in the page), drawn by the one renderer (views.js),
// which asks GET /api/v1/datasets/{id}/figures again for a zoom (min/max-decimated data of the
// visible range, a few thousand points per channel whatever the record length) or a pick.

import { api, el, showError } from "./api.js";
import { EDITED, readMeta } from "./meta_fields.js";
import { renderViews } from "./views.js";

const info = JSON.parse(document.getElementById("dataset-data").textContent);
// ---------- metadata ----------
const metaForm = document.getElementById("meta-form");
// Everything in meta besides the four fields above, as JSON (a key removed here is deleted).
const otherBox = metaForm.elements.other_meta;
let otherMeta = Object.fromEntries(Object.entries(info.meta || {}).filter(([k]) => !EDITED.includes(k)));
otherBox.value = JSON.stringify(otherMeta, null, 1);
metaForm.addEventListener("submit", async (e) => {
  e.preventDefault();
  const err = document.getElementById("meta-error");
  const stat = document.getElementById("meta-status");
  err.hidden = true;
  const f = metaForm.elements;
  let meta;
  try {
    meta = readMeta(metaForm, { clearing: true }); // an emptied field deletes the stored value
    const other = otherBox.value.trim() === "" ? {} : JSON.parse(otherBox.value);
    if (other === null || typeof other !== "object" || Array.isArray(other)) throw new Error("Other metadata must be a JSON object");
    for (const k of Object.keys(otherMeta)) if (!(k in other)) meta[k] = null;
    for (const [k, v] of Object.entries(other)) if (!EDITED.includes(k)) meta[k] = v;
  } catch (ex) { showError(err, ex instanceof SyntaxError ? new Error(`Other metadata is not JSON: ${ex.message}`) : ex); return; }
  const body = { name: f.name.value.trim(), tags: f.tags.value.split(",").map((t) => t.trim()).filter(Boolean), meta };
  stat.textContent = "saving…"; stat.className = "status";
  try {
    const ds = await api(`datasets/${info.id}`, { method: "PATCH", body });
    document.getElementById("ds-name").textContent = ds.name;
    document.title = `Dataset ${ds.name} · DDFS Lab`;
    info.meta = ds.meta;
    otherMeta = Object.fromEntries(Object.entries(ds.meta || {}).filter(([k]) => !EDITED.includes(k)));
    otherBox.value = JSON.stringify(otherMeta, null, 1);
    stat.textContent = "saved"; stat.className = "status ok";
  } catch (ex) {
    stat.textContent = "";
    showError(err, ex);
  }
});

// ---------- plots ----------
const container = document.getElementById("dataset-views");
const status = document.getElementById("plot-status");
const views = JSON.parse(document.getElementById("dataset-views-data").textContent);
renderViews(container, views, { name: `dataset-${info.id}` })
  .then(() => {
    status.textContent = views.figures.length ? "" : "Nothing to plot.";
    document.body.dataset.plotReady = "1";
  })
  .catch((err) => {
    status.textContent = "";
    container.replaceChildren(el("p", { class: "error" }, `Cannot draw the plot: ${err.text || err.message || err}`));
  });
