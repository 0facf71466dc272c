// Dataset page: metadata editing and the plots of the stored channels.
//
// Plots fetch min/max-decimated data (GET /api/v1/datasets/{id}/data) for the visible range
// only: a few thousand points per channel whatever the record length, refetched on every zoom,
// so a 2.4 M-sample record stays fluid and no response grows past a few hundred kB.

import { api, el, showError } from "./api.js";
import { EDITED, readMeta } from "./meta_fields.js";
import { axis, axisTitle, colour, config, layout, plotText, whenPlotly } from "./theme.js";

const info = JSON.parse(document.getElementById("dataset-data").textContent);
const units = Object.fromEntries(info.channels.map((c) => [c.name, c.unit]));
// Channels the server derives for this kind (sync_error: y2 - y1 and the tracking errors).
for (const d of info.derived || []) units[d.name] = d.unit;
// Small SI quantities drawn in micro-units: errors of a few um read as "3.2 um", not "3.2e-6 m".
const MICRO = { m: "µm", rad: "µrad" };
const plotBox = document.getElementById("plot");
const status = document.getElementById("plot-status");
const hint = document.getElementById("plot-hint");
// Points per channel for the visible range: one min/max pair per two horizontal pixels, which
// looks the same as one per pixel and halves the response.
const POINTS = Math.max(800, Math.min(4000, Math.round(plotBox.clientWidth || 1200)));
const SCATTER_POINTS = 8000;
const JSON_BUDGET_BYTES = 900_000; // issue 7: no page response over 1 MB
const MAX_DEFAULT_CHANNELS = 8;

// ---------- metadata ----------
const metaForm = document.getElementById("meta-form");
// Everything in meta besides the four fields above, as JSON (a key removed here is deleted).
const otherBox = metaForm.elements.other_meta;
let otherMeta = Object.fromEntries(Object.entries(info.meta || {}).filter(([k]) => !EDITED.includes(k)));
otherBox.value = JSON.stringify(otherMeta, null, 1);
metaForm.addEventListener("submit", async (e) => {
  e.preventDefault();
  const err = document.getElementById("meta-error");
  const stat = document.getElementById("meta-status");
  err.hidden = true;
  const f = metaForm.elements;
  let meta;
  try {
    meta = readMeta(metaForm, { clearing: true }); // an emptied field deletes the stored value
    const other = otherBox.value.trim() === "" ? {} : JSON.parse(otherBox.value);
    if (other === null || typeof other !== "object" || Array.isArray(other)) throw new Error("Other metadata must be a JSON object");
    for (const k of Object.keys(otherMeta)) if (!(k in other)) meta[k] = null;
    for (const [k, v] of Object.entries(other)) if (!EDITED.includes(k)) meta[k] = v;
  } catch (ex) { showError(err, ex instanceof SyntaxError ? new Error(`Other metadata is not JSON: ${ex.message}`) : ex); return; }
  const body = { name: f.name.value.trim(), tags: f.tags.value.split(",").map((t) => t.trim()).filter(Boolean), meta };
  stat.textContent = "saving…"; stat.className = "status";
  try {
    const ds = await api(`datasets/${info.id}`, { method: "PATCH", body });
    document.getElementById("ds-name").textContent = ds.name;
    document.title = `Dataset ${ds.name} · DDFS Lab`;
    info.meta = ds.meta;
    otherMeta = Object.fromEntries(Object.entries(ds.meta || {}).filter(([k]) => !EDITED.includes(k)));
    otherBox.value = JSON.stringify(otherMeta, null, 1);
    stat.textContent = "saved"; stat.className = "status ok";
  } catch (ex) {
    stat.textContent = "";
    showError(err, ex);
  }
});

// ---------- plots ----------
const done = (text) => { status.textContent = text; };
function markDrawn() {
  if (!document.body.dataset.plotReady) {
    document.body.dataset.plotReady = "1";
    performance.mark("ddfs:first-plot");
  }
}

function uniformTime() {
  return info.abscissa === "time" && info.sample_rate && units.time !== undefined;
}

/** (factor, unit) a channel is drawn in: its SI unit, or micro-units for the names in ``micro``. */
function displayUnit(name, micro) {
  const unit = units[name];
  return micro.has(name) && MICRO[unit] ? [1e6, MICRO[unit]] : [1, unit];
}

async function timeSeries(Plotly, { first = [], micro = new Set() } = {}) {
  const xName = info.abscissa && units[info.abscissa] !== undefined ? info.abscissa : null;
  const stored = info.channels.map((c) => c.name).filter((n) => n !== xName);
  const ys = [...first, ...stored.filter((n) => !first.includes(n))];
  if (!ys.length) { done("No channels to plot."); return; }
  const shown = new Set(first.length ? first : ys.slice(0, MAX_DEFAULT_CHANNELS));
  const t0 = xName ? info.channels.find((c) => c.name === xName).minimum : 0;
  let controller = null;
  let range = null;

  const controls = document.getElementById("plot-controls");
  for (const n of ys) {
    const box = el("input", { type: "checkbox", checked: shown.has(n), value: n });
    box.addEventListener("change", () => { box.checked ? shown.add(n) : shown.delete(n); draw(); });
    controls.append(el("label", {}, box, `${n} (${displayUnit(n, micro)[1] || "–"})`));
  }

  async function fetchRange() {
    const channels = ys.filter((n) => shown.has(n));
    const query = { channels, max_points: POINTS };
    if (uniformTime()) {
      // Uniform sampling: ask by sample index and rebuild time here, so the time channel is
      // neither loaded on the server nor sent.
      if (range) {
        const clamp = (i) => Math.min(info.n_samples, Math.max(0, i));
        query.start = clamp(Math.floor((range[0] - t0) * info.sample_rate));
        query.stop = clamp(Math.ceil((range[1] - t0) * info.sample_rate) + 1);
        if (query.stop - query.start < 2) { query.stop = clamp(query.start + 2); query.start = clamp(query.stop - 2); }
      }
    } else if (xName) {
      query.x = xName;
      if (range) { query.x_min = range[0]; query.x_max = range[1]; }
    }
    controller?.abort();
    controller = new AbortController();
    return { channels, data: await api(`datasets/${info.id}/data`, { query, signal: controller.signal }) };
  }

  function xsOf(data, name) {
    if (data.x && data.x[name]) return data.x[name];
    const idx = data.index?.[name] ?? Array.from({ length: data.channels[name].length }, (_, i) => data.start + i);
    if (uniformTime()) return idx.map((i) => t0 + i / info.sample_rate);
    return idx;
  }

  async function draw() {
    status.textContent = "loading…";
    let got;
    try { got = await fetchRange(); } catch (err) { if (err.name !== "AbortError") done(err.text || String(err)); return; }
    const { channels, data } = got;
    const n = channels.length;
    const gap = n > 1 ? 0.035 : 0;
    const h = (1 - gap * (n - 1)) / Math.max(n, 1);
    const traces = [];
    const lay = layout({
      showlegend: false, hovermode: "x unified", uirevision: "keep",
      height: Math.max(380, 70 + 150 * n),
      margin: { l: 80, r: 20, t: 10, b: 50 },
      xaxis: axis(xName ? axisTitle(xName, units[xName]) : "sample index (–)", { range: range || undefined, autorange: range ? false : true, anchor: n > 1 ? `y${n}` : "y" }),
    });
    channels.forEach((name, i) => {
      const key = i === 0 ? "yaxis" : `yaxis${i + 1}`;
      const top = 1 - i * (h + gap);
      const [factor, unit] = displayUnit(name, micro);
      const yv = factor === 1 ? data.channels[name] : data.channels[name].map((v) => (v === null ? null : v * factor));
      lay[key] = axis(axisTitle(name, unit), { domain: [Math.max(0, top - h), top], anchor: "x", title: { text: axisTitle(name, unit), standoff: 4, font: { size: 11 } } });
      traces.push({ type: "scatter", mode: "lines", name: plotText(name), x: xsOf(data, name), y: yv, yaxis: i === 0 ? "y" : `y${i + 1}`,
        line: { color: colour("measured"), width: 1 }, hovertemplate: `${plotText(name)}: %{y:.5g} ${plotText(unit || "")}<extra></extra>` });
    });
    plotBox.style.minHeight = "0";
    await Plotly.react(plotBox, traces, lay, config(`dataset-${info.id}`));
    markDrawn();
    if (!plotBox.dataset.zoomBound) { plotBox.dataset.zoomBound = "1"; plotBox.on("plotly_relayout", onRelayout); }
    const count = data.stop - data.start;
    done(data.decimated ? `${count.toLocaleString("en")} samples in view, min/max-decimated to ≤ ${POINTS} points per channel` : `${count.toLocaleString("en")} samples in view, all shown`);
    hint.textContent = "Drag to zoom (finer data is fetched for the range), double-click to reset. The camera button saves PNG, the arrow SVG.";
  }

  let timer = null;
  function onRelayout(ev) {
    let next = range;
    if (ev["xaxis.autorange"]) next = null;
    else if (ev["xaxis.range[0]"] !== undefined) next = [Number(ev["xaxis.range[0]"]), Number(ev["xaxis.range[1]"])];
    else if (Array.isArray(ev["xaxis.range"])) next = ev["xaxis.range"].map(Number);
    else return;
    range = next;
    clearTimeout(timer);
    timer = setTimeout(draw, 120);
  }
  await draw();
}

function frfPairs() {
  const names = new Set(info.channels.map((c) => c.name));
  return [...names].filter((n) => n.endsWith("_re") && names.has(`${n.slice(0, -3)}_im`)).map((n) => n.slice(0, -3));
}

// Colour per response channel, dash per excitation: 10 x 4 traces stay told apart.
// The palette is pages/theme.py's TRACE_COLOURS, read from the page's CSS variables.
const TRACE_COLOURS = Array.from({ length: 10 }, (_, k) => colour(`trace_${k}`));
const TRACE_DASHES = ["solid", "dash", "dot", "dashdot"];
const DEFAULT_FRF_TRACES = 8;

/** "<output>__<input>" (the naming of frf_estimate and the importers), else the pair name alone. */
function splitPair(p) {
  const at = p.lastIndexOf("__");
  return at > 0 ? [p.slice(0, at), p.slice(at + 2)] : [p, ""];
}

/** Channels over the whole line range, every line (no decimation: re and im must stay paired),
 * in as many requests as keep each response under the page budget (about 20 bytes a number). */
async function wholeChannels(names) {
  const n = info.n_samples;
  const numbers = Math.floor(JSON_BUDGET_BYTES / 20);
  const perRequest = Math.max(1, Math.floor(numbers / n)); // channels of n lines in one response
  const lines = perRequest > 1 ? n : Math.max(2, numbers); // a very long FRF: windows of lines
  const out = {};
  for (let i = 0; i < names.length; i += perRequest) {
    const group = names.slice(i, i + perRequest);
    for (let start = 0; start < n; start += lines) {
      const stop = Math.min(n, start + lines);
      const data = await api(`datasets/${info.id}/data`, { query: { channels: group, start, stop, max_points: Math.max(4, stop - start) } });
      for (const name of group) (out[name] ||= []).push(...data.channels[name]);
    }
  }
  return out;
}

/** The FRF viewer: magnitude (dB re 1 of the FRF's own unit), coherence under it where it exists,
 * phase, over every frequency line. A picker chooses responses x excitations of one quantity
 * (traces of different units never share an axis); the legend sits outside the plot. */
async function bode(Plotly) {
  const pairs = frfPairs();
  if (!pairs.length) return timeSeries(Plotly);
  const quantities = [...new Set(pairs.map((p) => units[`${p}_re`] || ""))];
  const controls = document.getElementById("plot-controls");
  const state = { unit: quantities[0], picked: new Set(), log: true };
  const byUnit = (u) => pairs.filter((p) => (units[`${p}_re`] || "") === u);
  const outputsOf = (list) => [...new Set(list.map((p) => splitPair(p)[0]))];
  const inputsOf = (list) => [...new Set(list.map((p) => splitPair(p)[1]))];
  const cache = {};

  function defaults() {
    const list = byUnit(state.unit);
    const firstInput = inputsOf(list)[0];
    state.picked = new Set(list.filter((p) => splitPair(p)[1] === firstInput).slice(0, DEFAULT_FRF_TRACES));
  }

  function picker() {
    const list = byUnit(state.unit);
    const outs = outputsOf(list), ins = inputsOf(list);
    const box = el("div", { class: "frf-picker" });
    if (quantities.length > 1) {
      const q = el("select", { id: "frf-quantity", "aria-label": "FRF quantity (unit)" }, quantities.map((u) => el("option", { value: u, selected: u === state.unit }, u || "–")));
      q.addEventListener("change", () => { state.unit = q.value; defaults(); picker(); draw(); });
      box.append(el("label", {}, "Quantity ", q));
    }
    const table = el("table", { class: "frf-grid", id: "frf-grid" },
      el("thead", {}, el("tr", {}, el("th", {}, "response \\ excitation"), ins.map((i) => el("th", { class: "mono" }, i || "–")))),
      el("tbody", {}, outs.map((o, oi) => el("tr", {}, el("th", { class: "mono", scope: "row" }, el("span", { class: "swatch", "data-colour": TRACE_COLOURS[oi % TRACE_COLOURS.length] }), o),
        ins.map((i) => {
          const p = list.find((x) => splitPair(x)[0] === o && splitPair(x)[1] === i);
          if (!p) return el("td", {}, "");
          const c = el("input", { type: "checkbox", checked: state.picked.has(p), "data-pair": p, "aria-label": `${o} / ${i}` });
          c.addEventListener("change", () => { c.checked ? state.picked.add(p) : state.picked.delete(p); draw(); });
          return el("td", {}, c);
        })))));
    const scale = el("button", { type: "button", class: "btn", id: "frf-scale", "aria-pressed": String(state.log) }, state.log ? "Frequency: log" : "Frequency: linear");
    scale.addEventListener("click", () => {
      state.log = !state.log;
      scale.textContent = state.log ? "Frequency: log" : "Frequency: linear";
      scale.setAttribute("aria-pressed", String(state.log));
      whenPlotly().then((P) => P.relayout(plotBox, { "xaxis.type": state.log ? "log" : "linear" }));
    });
    box.append(el("details", { class: "frf-channels", open: outs.length * ins.length <= 24 },
      el("summary", {}, `${list.length} FRFs (${outs.length} responses x ${ins.length} excitations): pick the traces`), table), scale);
    controls.replaceChildren(box);
    for (const sw of box.querySelectorAll(".swatch")) sw.style.background = sw.dataset.colour; // set from JS: no inline style in HTML
  }

  async function draw() {
    const list = byUnit(state.unit).filter((p) => state.picked.has(p));
    const outs = outputsOf(byUnit(state.unit)), ins = inputsOf(byUnit(state.unit));
    const coh = [...new Set(list.map((p) => `${splitPair(p)[0]}__coh`))].filter((c) => units[c] !== undefined);
    const generic = info.channels.map((c) => c.name).filter((n) => /coh/i.test(n) && !n.includes("__"));
    const coherence = coh.length ? coh : generic;
    const wanted = ["frequency", ...list.flatMap((p) => [`${p}_re`, `${p}_im`]), ...coherence].filter((n) => !(n in cache));
    status.textContent = "loading…";
    Object.assign(cache, await wholeChannels(wanted));
    const f = cache.frequency;
    const rows = coherence.length ? 3 : 2;
    const domains = rows === 3 ? [[0.5, 1], [0.32, 0.46], [0, 0.28]] : [[0.42, 1], [0, 0.36]];
    const traces = [];
    for (const p of list) {
      const [o, i] = splitPair(p);
      const line = { color: TRACE_COLOURS[outs.indexOf(o) % TRACE_COLOURS.length], dash: TRACE_DASHES[ins.indexOf(i) % TRACE_DASHES.length], width: 1.3 };
      const re = cache[`${p}_re`], im = cache[`${p}_im`];
      const mag = re.map((r, k) => (r === null || im[k] === null ? null : 20 * Math.log10(Math.hypot(r, im[k]))));
      const ph = re.map((r, k) => (r === null || im[k] === null ? null : (Math.atan2(im[k], r) * 180) / Math.PI));
      traces.push({ type: "scatter", mode: "lines", name: plotText(i ? `${o} / ${i}` : o), x: f, y: mag, line, legendgroup: p, hovertemplate: `%{x:.4g} Hz: %{y:.1f} dB<extra>${plotText(p)}</extra>` });
      traces.push({ type: "scatter", mode: "lines", name: `∠${plotText(p)}`, x: f, y: ph, yaxis: rows === 3 ? "y3" : "y2", line: { ...line, width: 1 }, legendgroup: p, showlegend: false });
    }
    for (const c of coherence) {
      const o = c.replace(/__coh$/, "");
      traces.push({ type: "scatter", mode: "lines", name: plotText(`coherence ${o}`), x: f, y: cache[c], yaxis: "y2",
        line: { color: outs.includes(o) ? TRACE_COLOURS[outs.indexOf(o) % TRACE_COLOURS.length] : colour("neutral"), width: 1 }, legendgroup: `coh-${o}`, showlegend: false });
    }
    const ref = state.unit ? `dB re 1 ${state.unit}` : "dB"; // an FRF file without units says so
    const quantity = info.meta?.quantity ? `${info.meta.quantity} ` : "";
    const lay = layout({
      height: 660, hovermode: "x unified", showlegend: true,
      legend: { orientation: "v", x: 1.02, xanchor: "left", y: 1, yanchor: "top", font: { size: 11 } },
      margin: { l: 80, r: 20, t: 20, b: 50 },
      xaxis: axis(axisTitle("frequency", "Hz"), { type: state.log ? "log" : "linear", anchor: rows === 3 ? "y3" : "y2" }),
      yaxis: axis(plotText(`${quantity}|H| (${ref})`), { domain: domains[0] }),
    });
    if (rows === 3) {
      lay.yaxis2 = axis("coherence (–)", { domain: domains[1], anchor: "x", range: [0, 1.05] });
      lay.yaxis3 = axis("phase (deg)", { domain: domains[2], anchor: "x", range: [-180, 180], dtick: 90 });
    } else lay.yaxis2 = axis("phase (deg)", { domain: domains[1], anchor: "x", range: [-180, 180], dtick: 90 });
    await Plotly.react(plotBox, traces, lay, config(`dataset-${info.id}-frf`));
    markDrawn();
    done(`${list.length} of ${pairs.length} FRFs, every one of ${info.n_samples} frequency lines`);
    hint.textContent = `Magnitude in ${ref}` + (coherence.length ? ", coherence under it" : "") + ", phase in degrees. Colour: response; dash: excitation. Pick traces above.";
  }

  defaults();
  picker();
  await draw();
}

async function friction(Plotly) {
  const hasAxis = units.axis !== undefined;
  if (units.velocity === undefined || units.force === undefined) return timeSeries(Plotly);
  const channels = hasAxis ? "force,axis" : "force";
  // x=velocity returns the velocity at exactly the samples kept for force, so the pairs stay true.
  const data = await api(`datasets/${info.id}/data`, { query: { channels, x: "velocity", max_points: SCATTER_POINTS } });
  const v = data.x.force, F = data.channels.force;
  let axisOf = () => 1;
  if (hasAxis) {
    const ax = data.channels.axis;
    const axIdx = data.index?.axis;
    const fIdx = data.index?.force;
    if (!data.decimated) axisOf = (i) => ax[i];
    else {
      // decimated separately: take the axis value of the last axis sample at or before each force sample
      axisOf = (i) => {
        let lo = 0, hi = axIdx.length - 1, target = fIdx[i];
        while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (axIdx[mid] <= target) lo = mid; else hi = mid - 1; }
        return ax[lo];
      };
    }
  }
  const groups = { 1: { x: [], y: [] }, 2: { x: [], y: [] } };
  F.forEach((f, i) => { const a = axisOf(i) === 2 ? 2 : 1; groups[a].x.push(v[i]); groups[a].y.push(f); });
  const traces = [1, 2].filter((a) => groups[a].x.length).map((a) => ({
    type: "scatter", mode: "markers", name: hasAxis ? `measured, axis y${a}` : "measured", x: groups[a].x, y: groups[a].y,
    marker: { color: colour(a === 1 ? "measured" : "axis_y2"), size: 4, opacity: 0.7 },
  }));
  await Plotly.newPlot(plotBox, traces, layout({ height: 480, xaxis: axis(axisTitle("velocity", units.velocity)), yaxis: axis(axisTitle("force", units.force)) }), config(`dataset-${info.id}-friction`));
  markDrawn();
  done(data.decimated ? `${F.length} of ${info.n_samples} samples (min/max of force per bucket)` : `${F.length} points`);
  hint.textContent = "Friction force against velocity. Fit the Stribeck model (eq. 20) with a friction_fit job.";
}

/** Synchronous-error runs: y2 - y1 and the tracking errors y_i - y_i,ref in um first (the four
 * positions drawn alone are four near-identical ramps), the stored channels behind the boxes. */
async function syncError(Plotly) {
  const derived = (info.derived || []).map((d) => d.name);
  await timeSeries(Plotly, { first: derived, micro: new Set(derived) });
  hint.textContent = "Synchronous error y2 - y1 and tracking errors y_i - y_i,ref, computed on the server from every sample, in µm. " + hint.textContent;
}

/** Pitch-error runs: theta_gx against time (above) and against the stage position (below). */
async function pitchError(Plotly) {
  await timeSeries(Plotly, { first: ["theta_gx", "position"].filter((n) => units[n] !== undefined), micro: new Set(["theta_gx"]) });
  if (units.theta_gx === undefined || units.position === undefined) return;
  const box = el("div", { id: "plot-position", class: "plot", "aria-label": "theta_gx against position" });
  plotBox.after(box);
  // x=position returns the position at exactly the samples kept for theta_gx: the pairs are true.
  const data = await api(`datasets/${info.id}/data`, { query: { channels: "theta_gx", x: "position", max_points: SCATTER_POINTS } });
  const [factor, unit] = displayUnit("theta_gx", new Set(["theta_gx"]));
  const trace = { type: "scatter", mode: "markers", name: "theta_gx", x: data.x.theta_gx, y: data.channels.theta_gx.map((v) => (v === null ? null : v * factor)),
    marker: { color: colour("measured"), size: 3 }, hovertemplate: `position %{x:.5g} ${plotText(units.position)}: %{y:.4g} ${unit}<extra></extra>` };
  await Plotly.newPlot(box, [trace], layout({ height: 360, xaxis: axis(axisTitle("position", units.position)), yaxis: axis(axisTitle("theta_gx", unit)) }), config(`dataset-${info.id}-pitch-position`));
  box.dataset.drawn = "1";
}

async function modalTable(Plotly) {
  const data = await api(`datasets/${info.id}/data`, { query: { channels: "mode,frequency" } });
  const trace = { type: "scatter", mode: "markers", name: "measured", x: data.channels.mode, y: data.channels.frequency, marker: { color: colour("measured"), size: 8 } };
  await Plotly.newPlot(plotBox, [trace], layout({ height: 400, xaxis: axis("mode (–)", { dtick: 1 }), yaxis: axis(axisTitle("natural frequency", "Hz")) }), config(`dataset-${info.id}-modes`));
  markDrawn();
  done(`${data.channels.mode.length} measured modes`);
}

/** Plotly's drawing calls, waiting for the bundle only when a plot is ready to be drawn. */
const lazyPlotly = {
  newPlot: async (...args) => (await whenPlotly()).newPlot(...args),
  react: async (...args) => (await whenPlotly()).react(...args),
};

async function main() {
  try {
    // Plotly.js (4.8 MB) and this module load in parallel (both async): each plot fetches its
    // data first and waits for Plotly only to draw, so the parse of Plotly overlaps the request.
    const Plotly = lazyPlotly;
    if (info.kind === "frf") await bode(Plotly);
    else if (info.kind === "friction") await friction(Plotly);
    else if (info.kind === "modal_table" && units.mode !== undefined) await modalTable(Plotly);
    else if (info.kind === "sync_error" && (info.derived || []).length) await syncError(Plotly);
    else if (info.kind === "pitch_error") await pitchError(Plotly);
    else await timeSeries(Plotly);
  } catch (err) {
    done("");
    plotBox.replaceChildren(el("p", { class: "error" }, `Cannot draw the plot: ${err.text || err.message || err}`));
  }
}
main();
