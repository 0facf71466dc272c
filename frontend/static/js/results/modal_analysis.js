// modal_analysis: the modes of a rig's model (frequency, name) and the comparison with the
// paper's Table 3 when the job returns it.

import { el } from "../api.js";
import { fmt, renderTable } from "../tables.js";
import { axis, axisTitle, colour, config, layout, MODEL_MEANING, whenPlotly } from "../theme.js";
import { renderGeneric } from "./generic.js";

export async function render(container, job) {
  const r = job.result || {};
  const model = job.params?.model || "paper";
  const modes = r.modes || [];
  const cfg = r.configuration || {};
  const zg = job.params?.Z_g ?? cfg.Z_g, xg = job.params?.X_g ?? cfg.X_g;
  container.append(el("h3", {}, `Modes (${model} model${zg != null ? `, Z_g = ${fmt(zg)} m` : ""}${xg != null ? `, X_g = ${fmt(xg)} m` : ""})`));
  container.append(renderTable([
    { key: "index", label: "Mode", num: true, value: (m) => m.index + 1 },
    { key: "name", label: "Name" },
    { key: "frequency_hz", label: "Frequency", unit: "Hz", num: true, format: (v) => fmt(v, 4) },
  ], modes, { csvName: `job-${job.id}-modes` }));
  const plot = el("div", { class: "plot" });
  container.append(plot);
  const Plotly = await whenPlotly();
  const elastic = modes.filter((m) => m.frequency_hz > 0);
  await Plotly.newPlot(plot, [{ type: "bar", name: `${model} model`, x: elastic.map((m) => `${m.index + 1}: ${m.name}`), y: elastic.map((m) => m.frequency_hz),
    marker: { color: colour(MODEL_MEANING[model] || "model") }, hovertemplate: "%{x}: %{y:.1f} Hz<extra></extra>" }],
  layout({ height: 360, xaxis: axis("mode (–)"), yaxis: axis(axisTitle("natural frequency", "Hz")) }), config(`job-${job.id}-modes`));
  if (Array.isArray(r.table3) && r.table3.length) {
    const block = el("div", { class: "result-block" }, el("h3", {}, "Against the paper's Table 3"));
    renderGeneric(block, r.table3, { name: `job-${job.id}-table3` });
    container.append(block);
  }
  if (job.rig_id != null) container.append(el("p", {}, el("a", { href: `/rigs/${job.rig_id}#modes` }, "Mode shapes and sweeps on the rig page →")));
  const rest = Object.fromEntries(Object.entries(r).filter(([k]) => !["modes", "table3"].includes(k)));
  if (Object.keys(rest).length) { const b = el("div", { class: "result-block" }, el("h3", {}, "Other results")); renderGeneric(b, rest, { name: `job-${job.id}` }); container.append(b); }
}
