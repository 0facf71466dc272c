// Manual pole picking on a modal_extract job's stabilisation diagram. UI only: the
// diagram, with every pole's frequency (x), order (y) and damping ratio (customdata), is built on
// the server (pages/figures/modal_extract.py) and drawn by views.js; the trace of fully stable
// poles says so in its meta. A click takes the fully stable pole nearest to it (a click on a pole
// that is not stable, or between poles, snaps to one that is) and the page says which it took; a
// second click on the same pole drops it. The button runs modal_extract again on the same datasets
// with exactly those poles, as a new job whose params name this one (from_job_id).

import { api, el } from "./api.js";

// Must match STABLE_META in pages/figures/modal_extract.py.
export const STABLE_META = "poles: fully stable";

function span(values) {
  const lo = Math.min(...values);
  const hi = Math.max(...values);
  return hi > lo ? hi - lo : 1;
}

// The fully stable pole nearest to (x Hz, y order), distances measured in fractions of each axis'
// range (what the eye sees as near on the diagram); null when the diagram has none.
export function nearestStablePole(data, x, y) {
  const stable = data.find((t) => t.meta === STABLE_META);
  if (!stable || !stable.x || !stable.x.length) return null;
  const all = data.filter((t) => Array.isArray(t.customdata));
  const xs = all.flatMap((t) => Array.from(t.x));
  const ys = all.flatMap((t) => Array.from(t.y));
  const [sx, sy] = [span(xs), span(ys)];
  let best = -1;
  let bestD = Infinity;
  for (let i = 0; i < stable.x.length; i += 1) {
    const d = ((stable.x[i] - x) / sx) ** 2 + ((stable.y[i] - y) / sy) ** 2;
    if (d < bestD) { bestD = d; best = i; }
  }
  return { frequency_hz: stable.x[best], order: stable.y[best], damping_ratio: stable.customdata[best] };
}

const poleText = (p) => `${p.frequency_hz.toFixed(2)} Hz, damping ratio ${p.damping_ratio.toFixed(4)} (order ${p.order})`;

export function attachPolePicking(container, job) {
  const plot = container.querySelector('[data-view="figure-stabilisation"]');
  if (!plot || typeof plot.on !== "function") return;
  const picks = [];
  const list = el("ul", { id: "picked-poles" });
  const run = el("button", { type: "button", id: "run-picked", disabled: "" }, "Run LSFD on the picked poles");
  const status = el("p", { class: "muted", id: "pick-status" },
    "Click the diagram to pick the fully stable pole nearest to the click (click it again to drop it).");
  const redraw = () => {
    list.replaceChildren(...picks.map((p) => el("li", {}, poleText(p))));
    if (picks.length) run.removeAttribute("disabled"); else run.setAttribute("disabled", "");
  };
  plot.on("plotly_click", (ev) => {
    const pt = ev.points?.[0];
    if (!pt || typeof pt.customdata !== "number") return;
    const pole = nearestStablePole(plot.data, pt.x, pt.y);
    status.className = "muted";
    if (!pole) {
      status.textContent = "The diagram has no fully stable pole: nothing was picked.";
      status.className = "error";
      return;
    }
    const snapped = pole.frequency_hz !== pt.x || pole.order !== pt.y;
    const at = picks.findIndex((p) => p.frequency_hz === pole.frequency_hz && p.order === pole.order);
    if (at >= 0) picks.splice(at, 1); else picks.push(pole);
    status.textContent = `${at >= 0 ? "Dropped" : "Took"} the fully stable pole at ${poleText(pole)}`
      + (snapped ? `, the nearest to the click at ${pt.x.toFixed(2)} Hz (order ${pt.y}), a pole that is not stable.` : ".");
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
