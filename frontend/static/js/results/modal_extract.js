// modal_extract: identified modes and the stabilisation diagram (poles per model order, the
// selected ones highlighted), plus an FRF fit overlay when the result carries one.

import { el } from "../api.js";
import { axis, axisTitle, colour, config, layout, whenPlotly } from "../theme.js";
import { renderGeneric } from "./generic.js";

export async function render(container, job) {
  const r = job.result || {};
  const modes = r.modes || [];
  container.append(el("h3", {}, "Identified modes"));
  renderGeneric(container, modes, { name: `job-${job.id}-modes` });
  const Plotly = await whenPlotly();
  // The diagram is kept per model order: one point per pole, at its order.
  const poles = r.stabilisation?.poles ?? (r.stabilisation?.orders || []).flatMap((o) => (o.poles || []).map((p) => ({ ...p, order: o.order })));
  if (Array.isArray(poles) && poles.length && poles[0].frequency_hz !== undefined) {
    container.append(el("h3", {}, "Stabilisation diagram"));
    const plot = el("div", { class: "plot" });
    container.append(plot);
    const stable = (p) => p.stable ?? (p.stable_frequency && p.stable_damping && p.stable_shape);
    const groups = [["stable", poles.filter(stable), colour("measured"), "circle"], ["not stable", poles.filter((p) => !stable(p)), colour("neutral"), "x"]];
    const traces = groups.filter(([, ps]) => ps.length).map(([name, ps, c, sym]) => ({
      type: "scatter", mode: "markers", name: `${name} poles`, x: ps.map((p) => p.frequency_hz), y: ps.map((p) => p.order),
      marker: { color: c, symbol: sym, size: 6 }, hovertemplate: "%{x:.2f} Hz, order %{y}<extra></extra>" }));
    const shapes = modes.filter((m) => m.frequency_hz !== undefined).map((m) => ({ type: "line", xref: "x", yref: "paper", x0: m.frequency_hz, x1: m.frequency_hz, y0: 0, y1: 1, line: { color: colour("selected"), width: 2 } }));
    traces.push({ type: "scatter", mode: "lines", name: "selected poles", x: [null], y: [null], line: { color: colour("selected"), width: 2 } });
    await Plotly.newPlot(plot, traces, layout({ height: 420, shapes, xaxis: axis(axisTitle("frequency", "Hz")), yaxis: axis("model order (–)") }), config(`job-${job.id}-stabilisation`));
  } else if (r.stabilisation) {
    const b = el("div", { class: "result-block" }, el("h3", {}, "Stabilisation"));
    renderGeneric(b, r.stabilisation, { name: `job-${job.id}-stabilisation` });
    container.append(b);
  }
  const fit = r.frf_fit;
  if (fit && Array.isArray(fit.frequency_hz)) {
    container.append(el("h3", {}, "FRF fit"));
    const plot = el("div", { class: "plot" });
    container.append(plot);
    const db = (re, im) => re.map((x, i) => 20 * Math.log10(Math.hypot(x, im[i])));
    const traces = [];
    if (fit.measured_re) traces.push({ type: "scatter", mode: "lines", name: "measured", x: fit.frequency_hz, y: db(fit.measured_re, fit.measured_im), line: { color: colour("measured"), width: 1.3 } });
    if (fit.fitted_re) traces.push({ type: "scatter", mode: "lines", name: "fitted modes", x: fit.frequency_hz, y: db(fit.fitted_re, fit.fitted_im), line: { color: colour("model"), width: 2, dash: "dash" } });
    await Plotly.newPlot(plot, traces, layout({ height: 400, xaxis: axis(axisTitle("frequency", "Hz")), yaxis: axis("magnitude (dB)") }), config(`job-${job.id}-frf-fit`));
  }
  const rest = Object.fromEntries(Object.entries(r).filter(([k]) => !["modes", "stabilisation", "frf_fit"].includes(k)));
  if (Object.keys(rest).length) { const b = el("div", { class: "result-block" }, el("h3", {}, "Other results")); renderGeneric(b, rest, { name: `job-${job.id}` }); container.append(b); }
}
