// Manual pole picking on a modal_extract job's stabilisation diagram. UI only: the
// diagram, with every pole's frequency (x), order (y) and damping ratio (customdata), is built on
// the server (pages/figures/modal_extract.py) and drawn by views.js. A click on a pole adds it to
// the list (a second click removes it); the button runs modal_extract again on the same datasets
// with exactly those poles, as a new job whose params name this one (from_job_id).

import { api, el } from "./api.js";

export function attachPolePicking(container, job) {
  const plot = container.querySelector('[data-view="figure-stabilisation"]');
  if (!plot || typeof plot.on !== "function") return;
  const picks = [];
  const list = el("ul", { id: "picked-poles" });
  const run = el("button", { type: "button", id: "run-picked", disabled: "" }, "Run LSFD on the picked poles");
  const status = el("p", { class: "muted" }, "Click poles on the diagram to pick them (click again to drop one).");
  const redraw = () => {
    list.replaceChildren(...picks.map((p) => el("li", {}, `${p.frequency_hz.toFixed(2)} Hz, damping ratio ${p.damping_ratio.toFixed(4)} (order ${p.order})`)));
    if (picks.length) run.removeAttribute("disabled"); else run.setAttribute("disabled", "");
  };
  plot.on("plotly_click", (ev) => {
    const pt = ev.points?.[0];
    if (!pt || typeof pt.customdata !== "number") return;
    const at = picks.findIndex((p) => p.frequency_hz === pt.x && p.order === pt.y);
    if (at >= 0) picks.splice(at, 1); else picks.push({ frequency_hz: pt.x, damping_ratio: pt.customdata, order: pt.y });
    redraw();
  });
  run.addEventListener("click", async () => {
    run.setAttribute("disabled", "");
    const poles = picks.map(({ frequency_hz, damping_ratio }) => ({ frequency_hz, damping_ratio }));
    const params = { ...(job.params || {}), poles, from_job_id: job.id };
    try {
      const created = await api("jobs", { method: "POST", body: { kind: job.kind, dataset_ids: job.dataset_ids, rig_id: job.rig_id ?? null, params } });
      window.location.href = `/jobs/${created.id}`;
    } catch (err) {
      status.textContent = err.text || String(err);
      status.className = "error";
      run.removeAttribute("disabled");
    }
  });
  plot.closest(".result-block").after(el("div", { class: "result-block", id: "pole-picking" }, el("h3", {}, "Pick poles"), status, list, run));
}
