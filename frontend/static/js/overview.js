import { api, showError } from "./api.js";
import { engineMissing, jobsTable } from "./jobs_common.js";

// The paper's rig under the name typed (a free default name when none is: "Paper rig (Tables 1-3) #2").
const newRig = document.getElementById("new-rig-form");
newRig?.addEventListener("submit", async (e) => {
  e.preventDefault();
  const button = document.getElementById("new-paper-rig");
  button.disabled = true;
  const name = newRig.elements.name.value.trim();
  try {
    const rig = await api("rigs/presets/paper", { method: "POST", query: { name: name || undefined } });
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
    box.replaceChildren(jobsTable(rows, { csvName: "recent-jobs", empty: "No jobs yet. Start one from the Jobs page.", compact: true }));
  } catch (err) {
    box.replaceChildren();
    const p = document.createElement("p");
    p.className = engineMissing(err) ? "muted" : "error";
    p.textContent = engineMissing(err) ? "Job engine not available on this server yet." : err.text || String(err);
    box.append(p);
  }
}
loadJobs();
