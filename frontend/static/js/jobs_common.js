// Shared by the overview, the jobs list and the job page.

import { ApiError, el } from "./api.js";
import { renderTable } from "./tables.js";

export const TERMINAL = new Set(["succeeded", "failed", "cancelled"]);

/** True when the server has no job API (404 on /api/v1/jobs...). */
export function engineMissing(err) { return err instanceof ApiError && (err.status === 404 || err.status === 405 || err.status === 501); }

export function showEngineMissing(err) {
  const box = document.getElementById("engine-missing");
  if (!box) return;
  box.hidden = false;
  const detail = document.getElementById("engine-missing-detail");
  if (detail) detail.textContent = `The job engine is not available on this server (${err.text}). Datasets and rigs work as usual; jobs can be started once the engine is installed.`;
}

export function badge(status) { return el("span", { class: "badge", "data-status": status }, status); }

export function when(iso) {
  if (!iso) return "–";
  const d = new Date(iso);
  return Number.isNaN(d.getTime()) ? iso : d.toISOString().slice(0, 16).replace("T", " ");
}

/** Links to a job's input datasets: the first few, then how many more (the job page lists all). */
const INPUTS_SHOWN = 3;
function inputsCell(ids, job) {
  if (!ids || !ids.length) return "–";
  const links = ids.slice(0, INPUTS_SHOWN).map((d, i) => [i ? ", " : "", el("a", { href: `/datasets/${d}` }, `#${d}`)]).flat();
  return ids.length > INPUTS_SHOWN ? [...links, " ", el("a", { href: `/jobs/${job.id}`, class: "muted" }, `+${ids.length - INPUTS_SHOWN} more`)] : links;
}

/** The jobs as a table; `compact` (a half-width card) leaves out the progress and rig columns. */
export function jobsTable(items, { csvName = "jobs", empty = "No jobs yet.", compact = false } = {}) {
  return renderTable([
    { key: "id", label: "Job", format: (v) => el("a", { href: `/jobs/${v}` }, `#${v}`) },
    { key: "kind", label: "Kind", format: (v) => el("span", { class: "kind" }, v) },
    { key: "status", label: "Status", format: (v) => badge(v) },
    ...(compact ? [] : [
      { key: "progress", label: "Progress", unit: "%", num: true, value: (r) => Math.round((r.progress ?? 0) * 100) },
      { key: "rig_id", label: "Rig", format: (v) => (v == null ? "–" : el("a", { href: `/rigs/${v}` }, `rig ${v}`)) }]),
    { key: "dataset_ids", label: "Inputs", value: (r) => (r.dataset_ids || []).join(" "), format: (_, r) => inputsCell(r.dataset_ids, r) },
    { key: "created_at", label: "Created (UTC)", format: (v) => el("span", { class: "nobr" }, when(v)) },
  ], items, { csvName, empty });
}
