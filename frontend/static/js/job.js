// Job page: live status over server-sent events (GET /api/v1/jobs/{id}/events), then the
// result: the figures and tables its kind's views built on the server, drawn by views.js.

import { api, el, showError } from "./api.js";
import { badge, engineMissing, showEngineMissing, TERMINAL, when } from "./jobs_common.js";
import { attachPolePicking } from "./pole_picking.js";
import { renderViews } from "./views.js";

const { id, can_write: canWrite } = JSON.parse(document.getElementById("job-data").textContent);
const POLL_MS = 2000;
let rendered = false;

/** Dataset links shown before the rest of a long list folds (a campaign's 18 inputs are one
 * click away, not six lines of the card). */
const LINKS_SHOWN = 4;

function links(ids, what) {
  if (!ids || !ids.length) return "–";
  const list = (part) => part.map((d, i) => [i ? ", " : "", el("a", { href: `/datasets/${d}` }, `${what} ${d}`)]).flat();
  if (ids.length <= LINKS_SHOWN + 2) return list(ids);
  return el("details", { class: "links-fold" }, el("summary", {}, list(ids.slice(0, LINKS_SHOWN)), ` and ${ids.length - LINKS_SHOWN} more`),
    list(ids.slice(LINKS_SHOWN)));
}

let known = {};
function show(update) {
  // Every message is merged into what the page knows: a message that carries only some fields
  // (a status) never blanks the kind, rig, inputs or parameters shown.
  const job = known = { ...known, ...update };
  document.getElementById("job-kind").textContent = job.kind;
  const state = document.getElementById("job-state");
  state.textContent = job.status; state.dataset.status = job.status;
  const pct = Math.round(100 * (job.progress ?? (job.status === "succeeded" ? 1 : 0)));
  const bar = document.getElementById("job-progress");
  bar.setAttribute("aria-valuenow", pct);
  bar.querySelector(".bar").style.width = `${pct}%`;
  document.getElementById("job-message").textContent = job.message || "";
  const cancel = document.getElementById("job-cancel");
  cancel.hidden = !canWrite || TERMINAL.has(job.status);
  if (job.error) showError(document.getElementById("job-error"), { message: typeof job.error === "string" ? job.error : JSON.stringify(job.error) });
  const facts = document.getElementById("job-facts");
  const row = (k, v) => [el("dt", {}, k), el("dd", {}, v)];
  facts.replaceChildren(
    ...row("Progress", `${pct} %`),
    ...row("Rig", job.rig_id == null ? "–" : [el("a", { href: `/rigs/${job.rig_id}` }, `rig ${job.rig_id}`), job.rig_revision ? ` at revision ${job.rig_revision}` : ""]),
    ...row("Inputs", links(job.dataset_ids, "dataset")),
    ...row("Outputs", links(job.output_dataset_ids, "dataset")),
    // Long parameter sets (model_update targets with shapes) fold away instead of running off the card.
    ...row("Parameters", el("details", { class: "params" }, el("summary", {}, `${Object.keys(job.params || {}).length} parameters`),
      el("pre", { class: "mono params-json" }, JSON.stringify(job.params || {}, null, 1)))),
    ...row("Created", `${when(job.created_at)} UTC`),
    ...row("Started", job.started_at ? `${when(job.started_at)} UTC` : "–"),
    ...row("Finished", job.finished_at ? `${when(job.finished_at)} UTC` : "–"),
    ...row("Attempts", String(job.attempts ?? "–")),
  );
  if (job.status === "succeeded" && !rendered) {
    rendered = true;
    const card = document.getElementById("result-card");
    card.hidden = false;
    const box = document.getElementById("job-result");
    box.replaceChildren();
    api(`jobs/${job.id}/figures`).then(async (views) => {
      await renderViews(box, views, { name: `job-${job.id}`, readOnly: !canWrite });
      box.dataset.state = "drawn";
      if (job.kind === "modal_extract" && canWrite) attachPolePicking(box, job);
    }).catch((err) => {
      document.getElementById("job-result").append(el("p", { class: "error" }, `Cannot show the result: ${err.text || err.message || err}`));
    });
  }
}

function follow() {
  if (!window.EventSource) return poll();
  const source = new EventSource(`/api/v1/jobs/${id}/events`);
  source.addEventListener("update", (e) => show(JSON.parse(e.data)));
  source.addEventListener("end", async () => {
    source.close();
    // "end" carries only the final status: read the whole job once more (its result, outputs
    // and finish time are written with that status), so the page is the job as it ended.
    try { show(await api(`jobs/${id}`)); } catch (err) { showError(document.getElementById("job-error"), err); }
  });
  source.onerror = () => {
    // The stream closed (server restart, proxy timeout): fall back to polling until terminal.
    source.close();
    poll();
  };
}

async function poll() {
  try {
    const job = await api(`jobs/${id}`);
    show(job);
    if (!TERMINAL.has(job.status)) setTimeout(poll, POLL_MS);
  } catch (err) { showError(document.getElementById("job-error"), err); }
}

document.getElementById("job-cancel").addEventListener("click", async () => {
  try { show(await api(`jobs/${id}/cancel`, { method: "POST" })); } catch (err) { showError(document.getElementById("job-error"), err); }
});

async function main() {
  let job;
  try { job = await api(`jobs/${id}`); }
  catch (err) {
    if (engineMissing(err) && !/job/i.test(err.detail)) { showEngineMissing(err); document.getElementById("job-card").hidden = true; return; }
    document.getElementById("job-state").textContent = err.status === 404 ? "not found" : "error";
    showError(document.getElementById("job-error"), err);
    return;
  }
  show(job);
  if (!TERMINAL.has(job.status)) follow();
}
main();
