// The configuration metadata an engineer types for a record: Z_g and X_g (m) and the names of
// the excitation (meta.inputs) and response (meta.outputs) channels. One reader and one set of
// fields for the upload form, the upload preview and the dataset page, all sent through the API
// (the upload's meta field, PATCH /api/v1/datasets/{id}).

import { el } from "./api.js";

export const EDITED = ["Z_g", "X_g", "inputs", "outputs"];

function names(text) { return text.split(",").map((s) => s.trim()).filter(Boolean); }

/** Fields for Z_g, X_g, inputs and outputs, filled from ``meta``; ``channels`` offers the names. */
export function metaFields(meta = {}, channels = [], prefix = "meta") {
  const list = channels.length ? `${prefix}-channel-names` : undefined;
  const number = (key, hint) => el("label", {}, `${key} (m)`, el("input", { name: key, type: "number", step: "any", inputmode: "decimal", placeholder: hint, value: meta[key] ?? "" }));
  const chans = (key, label) => el("label", { class: "wide" }, label, el("input", { name: key, list, autocomplete: "off", placeholder: "channel names, comma-separated", value: (meta[key] || []).join(", ") }));
  return el("div", { class: "meta-fields row" },
    number("Z_g", "e.g. 0.15"), number("X_g", "e.g. 0"),
    chans("inputs", "Inputs (excitation channels)"), chans("outputs", "Outputs (response channels)"),
    list ? el("datalist", { id: list }, channels.map((c) => el("option", { value: c.name ?? c }))) : null);
}

/**
 * The metadata in the fields under ``root``: {Z_g, X_g, inputs, outputs} with only what was typed,
 * or, with ``clearing``, null for an emptied field (a PATCH then deletes the stored value).
 * Throws an Error naming the field when a number field holds what the browser cannot read.
 */
export function readMeta(root, { clearing = false } = {}) {
  const meta = {};
  for (const key of ["Z_g", "X_g"]) {
    const field = root.querySelector(`input[name="${key}"]`);
    if (!field) continue;
    // A decimal comma or "15 mm" reads as "": say so rather than drop or delete the value.
    if (field.validity.badInput) throw new Error(`${key} must be a number in metres`);
    const raw = field.value.trim();
    if (raw !== "") meta[key] = Number(raw); else if (clearing) meta[key] = null;
  }
  for (const key of ["inputs", "outputs"]) {
    const field = root.querySelector(`input[name="${key}"]`);
    if (!field) continue;
    const list = names(field.value);
    if (list.length) meta[key] = list; else if (clearing) meta[key] = null;
  }
  return meta;
}

/** Empty the fields (after an upload: the next file is another configuration). */
export function clearMeta(root) {
  for (const key of EDITED) { const f = root.querySelector(`input[name="${key}"]`); if (f) f.value = ""; }
}
