import { api, showError } from "./api.js";
import { engineMissing, jobsTable } from "./jobs_common.js";

const button = document.getElementById("new-paper-rig");
button?.addEventListener("click", async () => {
  button.disabled = true;
  try {
    const rig = await api("rigs/presets/paper", { method: "POST" });
    window.location.href = `/rigs/${rig.id}`;
  } catch (err) {
    showError(document.getElementById("new-rig-error"), err);
    button.disabled = false;
  }
});

async function loadJobs() {
  const box = document.getElementById("overview-jobs");
  try {
    const [running, recent] = await Promise.all([
      api("jobs", { query: { status: "running", limit: 10 } }),
      api("jobs", { query: { limit: 8 } }),
    ]);
    const seen = new Set(running.items.map((j) => j.id));
    const rows = [...running.items, ...recent.items.filter((j) => !seen.has(j.id))];
    box.replaceChildren(jobsTable(rows, { csvName: "recent-jobs", empty: "No jobs yet. Start one from the Jobs page." }));
  } catch (err) {
    box.replaceChildren();
    const p = document.createElement("p");
    p.className = engineMissing(err) ? "muted" : "error";
    p.textContent = engineMissing(err) ? "Job engine not available on this server yet." : err.text || String(err);
    box.append(p);
  }
}
loadJobs();
