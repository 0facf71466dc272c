// Shared by the overview, the jobs list and the job page.

import { ApiError, el } from "./api.js";
import { fmt, renderTable } from "./tables.js";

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

export function jobsTable(items, { csvName = "jobs", empty = "No jobs yet." } = {}) {
  return renderTable([
    { key: "id", label: "Job", format: (v) => el("a", { href: `/jobs/${v}` }, `#${v}`) },
    { key: "kind", label: "Kind", format: (v) => el("span", { class: "kind" }, v) },
    { key: "status", label: "Status", format: (v) => badge(v) },
    { key: "progress", label: "Progress", unit: "%", num: true, value: (r) => (r.progress ?? 0) * 100, format: (v) => fmt(Math.round(v)) },
    { key: "rig_id", label: "Rig", format: (v) => (v == null ? "–" : el("a", { href: `/rigs/${v}` }, `rig ${v}`)) },
    { key: "dataset_ids", label: "Inputs", format: (v) => (v && v.length ? v.map((d, i) => [i ? ", " : "", el("a", { href: `/datasets/${d}` }, `#${d}`)]).flat() : "–") },
    { key: "created_at", label: "Created (UTC)", format: when },
  ], items, { csvName, empty });
}
