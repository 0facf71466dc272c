// friction_fit: the Stribeck model fitted per axis (eq. 20) drawn over the measured points,
// with the parameter table, standard errors and 95 % intervals.

import { api, el } from "../api.js";
import { fmt, renderTable } from "../tables.js";
import { axis, axisTitle, colour, config, layout, whenPlotly } from "../theme.js";
import { renderGeneric } from "./generic.js";

const UNITS = { F_C: "N", F_S: "N", v_s: "m/s", delta: "", F_v: "N s/m", rmse: "N" };
const PARAMS = ["F_C", "F_S", "v_s", "delta", "F_v"];
const SCATTER_POINTS = 8000;
const CURVE_POINTS = 400;

/** Eq. 20: F(v) = sign(v) [F_C + (F_S - F_C) exp(-|v / v_s|^delta)] + F_v v. */
export function stribeck(v, p) {
  const s = Math.sign(v);
  return s * (p.F_C + (p.F_S - p.F_C) * Math.exp(-Math.pow(Math.abs(v / p.v_s), p.delta))) + p.F_v * v;
}

function interval(fit, name) {
  const ci = fit.ci95?.[name];
  return Array.isArray(ci) ? ci : null;
}

export async function render(container, job) {
  const axes = job.result?.axes || {};
  const names = Object.keys(axes);
  const rows = [];
  for (const ax of names) {
    const fit = axes[ax];
    for (const p of PARAMS) {
      const ci = interval(fit, p);
      rows.push({ axis: ax, parameter: p, unit: UNITS[p] || "–", value: fit[p], stderr: fit.stderr?.[p], lo: ci?.[0], hi: ci?.[1] });
    }
    rows.push({ axis: ax, parameter: "rmse", unit: "N", value: fit.rmse, stderr: null, lo: null, hi: null });
  }
  container.append(el("h3", {}, "Fitted Stribeck parameters (eq. 20)"));
  container.append(renderTable([
    { key: "axis", label: "Axis" }, { key: "parameter", label: "Parameter", format: (v) => el("span", { class: "mono" }, v) },
    { key: "unit", label: "Unit" }, { key: "value", label: "Value", num: true, format: (v) => fmt(v, 5) },
    { key: "stderr", label: "Std. error", num: true }, { key: "lo", label: "95 % low", num: true }, { key: "hi", label: "95 % high", num: true },
  ], rows, { csvName: `job-${job.id}-friction-fit` }));

  const plot = el("div", { class: "plot" });
  container.append(plot);
  const Plotly = await whenPlotly();
  const traces = [];
  let vmax = 0;
  for (const dsId of job.dataset_ids || []) {
    try {
      const ds = await api(`datasets/${dsId}`);
      const hasAxis = ds.channels.some((c) => c.name === "axis");
      const data = await api(`datasets/${dsId}/data`, { query: { channels: hasAxis ? "force,axis" : "force", x: "velocity", max_points: SCATTER_POINTS } });
      const v = data.x.force, F = data.channels.force;
      const ax = hasAxis && !data.decimated ? data.channels.axis : null;
      for (const [k, a] of [[1, "y1"], [2, "y2"]]) {
        const keep = F.map((_, i) => (ax ? ax[i] === k : k === 1));
        const xs = v.filter((_, i) => keep[i]), ys = F.filter((_, i) => keep[i]);
        if (!xs.length) continue;
        vmax = Math.max(vmax, ...xs.map(Math.abs));
        traces.push({ type: "scatter", mode: "markers", name: `measured ${ax ? a : ""} (dataset ${dsId})`, x: xs, y: ys, marker: { size: 4, opacity: 0.6, color: colour(k === 1 ? "measured" : "axis_y2") } });
      }
    } catch (err) { container.append(el("p", { class: "error" }, `Dataset ${dsId}: ${err.text || err}`)); }
  }
  if (!vmax) vmax = Math.max(...names.map((a) => 10 * (axes[a].v_s || 1e-3)));
  names.forEach((ax, k) => {
    const fit = axes[ax];
    const vs = Array.from({ length: CURVE_POINTS }, (_, i) => -vmax + (2 * vmax * i) / (CURVE_POINTS - 1)).filter((x) => x !== 0);
    traces.push({ type: "scatter", mode: "lines", name: `fitted model, ${ax}`, x: vs, y: vs.map((x) => stribeck(x, fit)),
      line: { color: colour(k === 0 ? "model" : "model2"), width: 2.5 } });
  });
  await Plotly.newPlot(plot, traces, layout({ height: 460, xaxis: axis(axisTitle("velocity", "m/s")), yaxis: axis(axisTitle("friction force", "N")) }), config(`job-${job.id}-friction`));
  const rest = Object.fromEntries(Object.entries(job.result || {}).filter(([k]) => k !== "axes"));
  if (Object.keys(rest).length) { const b = el("div", { class: "result-block" }, el("h3", {}, "Other results")); renderGeneric(b, rest, { name: `job-${job.id}` }); container.append(b); }
}
