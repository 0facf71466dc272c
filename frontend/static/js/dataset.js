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
const FRF_FULL_LIMIT = 50000;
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

async function bode(Plotly) {
  const pairs = frfPairs();
  const coherence = info.channels.map((c) => c.name).filter((n) => /coh/i.test(n));
  if (!pairs.length) return timeSeries(Plotly);
  // Magnitude and phase need re and im at the same frequencies: fetch undecimated (FRFs are
  // short; very long ones are cut to the first FRF_FULL_LIMIT lines and the page says so).
  const wanted = [...pairs.flatMap((p) => [`${p}_re`, `${p}_im`]), ...coherence];
  // The frequency comes once, as a channel, and the line count keeps the response under the
  // page budget (about 20 bytes per JSON number).
  const n = Math.min(info.n_samples, FRF_FULL_LIMIT, Math.floor(JSON_BUDGET_BYTES / (20 * (wanted.length + 1))));
  const data = await api(`datasets/${info.id}/data`, { query: { channels: ["frequency", ...wanted], start: 0, stop: n, max_points: Math.max(4, n) } });
  const f = data.channels.frequency;
  const rows = coherence.length ? 3 : 2;
  const domains = rows === 3 ? [[0.5, 1], [0.22, 0.46], [0, 0.16]] : [[0.42, 1], [0, 0.36]];
  const traces = [];
  const greys = [colour("measured"), colour("axis_y2"), colour("neutral")];
  pairs.forEach((p, k) => {
    const re = data.channels[`${p}_re`], im = data.channels[`${p}_im`];
    const mag = re.map((r, i) => (r === null || im[i] === null ? null : 20 * Math.log10(Math.hypot(r, im[i]))));
    const ph = re.map((r, i) => (r === null || im[i] === null ? null : (Math.atan2(im[i], r) * 180) / Math.PI));
    const c = greys[k % greys.length];
    traces.push({ type: "scatter", mode: "lines", name: `|${plotText(p)}|`, x: f, y: mag, line: { color: c, width: 1.3 }, legendgroup: p });
    traces.push({ type: "scatter", mode: "lines", name: `∠${p}`, x: f, y: ph, yaxis: "y2", line: { color: c, width: 1 }, legendgroup: p, showlegend: false });
  });
  coherence.forEach((name) => traces.push({ type: "scatter", mode: "lines", name, x: f, y: data.channels[name], yaxis: "y3", line: { color: colour("neutral"), width: 1 } }));
  const unit = units[`${pairs[0]}_re`] || "–";
  const lay = layout({
    height: 620, hovermode: "x unified",
    xaxis: axis(axisTitle("frequency", "Hz"), { anchor: rows === 3 ? "y3" : "y2" }),
    yaxis: axis(unit === "–" ? "magnitude (dB)" : `magnitude (dB re 1 ${unit})`, { domain: domains[0] }),
    yaxis2: axis("phase (deg)", { domain: domains[1], anchor: "x", range: [-180, 180], dtick: 90 }),
  });
  if (rows === 3) lay.yaxis3 = axis("coherence (–)", { domain: domains[2], anchor: "x", range: [0, 1.05] });
  await Plotly.newPlot(plotBox, traces, lay, config(`dataset-${info.id}-bode`));
  markDrawn();
  done(info.n_samples > n ? `first ${n} of ${info.n_samples} lines` : `${n} frequency lines`);
  hint.textContent = "Bode plot: magnitude in dB, phase in degrees" + (coherence.length ? ", coherence underneath." : ".");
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
