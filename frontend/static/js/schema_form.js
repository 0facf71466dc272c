// A form for any job kind's parameters, generated from its JSON Schema (GET /api/v1/jobs/kinds:
// params_schema, with params_defaults: the values the server takes when a field is left out).
//
// Every parameter gets an input: numbers with their unit, choices as selects, nested objects
// ($ref: noise, frf, extract) as sub-forms, discriminated unions (a trajectory's kind) as a
// select that swaps the sub-form, lists as editable rows (of values, or of sub-forms: fit_on,
// targets), name -> value maps (gains, plant and design overrides) as rows of a name and a value,
// and anything else as JSON. A field left at its default is not sent (the server fills it in);
// a nested object that differs from its default is sent whole. The form computes nothing: it
// turns inputs into the JSON the API validates, and the server's 422 names the field.

import { el } from "./api.js";

const same = (a, b) => JSON.stringify(a) === JSON.stringify(b);

/** A schema with its $ref (or a lone allOf [$ref]) replaced by the definition, keeping the
 * referring schema's own keys (description, default). */
function resolve(schema, defs) {
  let s = schema || {};
  for (let guard = 0; guard < 16; guard += 1) {
    const ref = s.$ref || (Array.isArray(s.allOf) && s.allOf.length === 1 ? s.allOf[0].$ref : null);
    if (!ref) break;
    const { $ref, allOf, ...own } = s;
    s = { ...defs[ref.split("/").pop()], ...own };
  }
  return s;
}

/** What kind of input a schema needs. */
function classify(schema, defs) {
  const s = resolve(schema, defs);
  if (s.oneOf && s.discriminator) return { kind: "union", s };
  const alts = s.anyOf || (s.oneOf && !s.discriminator ? s.oneOf : null);
  if (alts) {
    const real = alts.map((a) => resolve(a, defs)).filter((a) => a.type !== "null");
    const nullable = real.length < alts.length;
    if (real.length === 1) {
      const inner = classify({ ...real[0], description: s.description, unit: s.unit ?? real[0].unit, title: s.title }, defs);
      return { ...inner, nullable: true, s: { ...inner.s, default: s.default } };
    }
    return { kind: "alternatives", s, alts: real, nullable };
  }
  if (Array.isArray(s.enum) || s.const !== undefined) return { kind: "enum", s };
  if (s.type === "boolean") return { kind: "boolean", s };
  if (s.type === "number" || s.type === "integer") return { kind: "number", s };
  if (s.type === "array") {
    const items = resolve(s.items || {}, defs);
    if (Array.isArray(items.enum)) return { kind: "checks", s, items };
    if (items.type === "object" && items.properties) return { kind: "rows", s, items };
    if (["number", "integer", "string"].includes(items.type)) return { kind: "list", s, items };
    return { kind: "json", s };
  }
  if (s.type === "object") {
    if (s.properties) return { kind: "object", s };
    const values = typeof s.additionalProperties === "object" ? s.additionalProperties : null;
    if (values) return { kind: "map", s, values };
    return { kind: "json", s };
  }
  if (s.type === "string") return { kind: "text", s };
  return { kind: "json", s };
}

function labelOf(name, s) {
  // pydantic's automatic title ("Z G" for Z_g) says less than the name itself
  const auto = s.title && s.title.toLowerCase() === String(name).replace(/_/g, " ").toLowerCase();
  return !s.title || auto ? String(name) : s.title;
}

const idOf = (path) => `param-${path.join("-").replace(/[^\w-]/g, "_")}`;

/** A field's frame: label, the input(s), its unit, description and the slot for the server's error. */
function frame(path, s, control, { required = false, wide = false } = {}) {
  const id = idOf(path);
  const name = path[path.length - 1];
  return el("div", { class: wide ? "param param-wide" : "param", "data-name": path.join("."), "data-path": path.join(".") },
    el("label", { for: id }, el("span", { class: "mono" }, labelOf(name, s)), required ? el("abbr", { title: "required" }, "*") : null),
    control, el("span", { class: "unit" }, s.unit ?? ""),
    el("small", { id: `${id}-help`, class: "muted" }, s.description || ""),
    el("small", { id: `${id}-error`, class: "field-error", role: "alert" }));
}

/** A number from an input's text; undefined when empty; an Error for text that is no number. */
function parseNumber(raw, integer) {
  const t = String(raw).trim();
  if (t === "") return undefined;
  const v = Number(t);
  if (!Number.isFinite(v) || (integer && !Number.isInteger(v))) return new Error(`${t} is not ${integer ? "an integer" : "a number"}`);
  return v;
}

/** A scalar input (number, text, choice, yes/no). Its read() gives the value (undefined: empty). */
function scalarInput(c, path, initial) {
  const id = idOf(path);
  const s = c.s;
  let input;
  if (c.kind === "enum") {
    const choices = Array.isArray(s.enum) ? s.enum : [s.const];
    const options = (c.nullable ? [el("option", { value: "" }, "default")] : [])
      .concat(choices.map((v) => el("option", { value: String(v), selected: v === initial }, String(v))));
    input = el("select", { id }, options);
    return { input, read: () => (input.value === "" ? (c.nullable ? null : undefined) : choices.find((v) => String(v) === input.value)) };
  }
  if (c.kind === "boolean") {
    input = el("input", { id, type: "checkbox", checked: Boolean(initial) });
    return { input, read: () => input.checked };
  }
  if (c.kind === "number") {
    input = el("input", { id, type: "text", inputmode: "decimal", value: initial ?? "", placeholder: initial == null ? "default" : null,
      "data-type": s.type });
    return { input, read: () => { const v = parseNumber(input.value, s.type === "integer"); return v === undefined && c.nullable ? null : v; } };
  }
  input = el("input", { id, value: initial ?? "", placeholder: initial == null ? "default" : null });
  return { input, read: () => (input.value === "" ? (c.nullable ? null : undefined) : input.value) };
}

/** One widget for the schema `schema` at `path`, starting from `initial`. Returns {node, read}:
 * read() gives the value as the API takes it (an Error where an input cannot be read). */
export function widget(schema, path, initial, defs, { required = false } = {}) {
  const c = classify(schema, defs);
  const s = c.s;
  switch (c.kind) {
    case "enum": case "boolean": case "number": case "text": {
      const w = scalarInput(c, path, initial);
      return { node: frame(path, s, w.input, { required }), read: w.read };
    }
    case "object": return objectWidget(s, path, initial, defs);
    case "union": return unionWidget(s, path, initial, defs);
    case "alternatives": return alternativesWidget(c, path, initial, defs, required);
    case "checks": return checksWidget(c, path, initial);
    case "list": return listWidget(c, path, initial, required);
    case "rows": return rowsWidget(c, path, initial, defs, required);
    case "map": return mapWidget(c, path, initial, defs, required);
    default: return jsonWidget(s, path, initial, required);
  }
}

/** A nested object (noise, frf, extract): its fields, each from its own initial value. */
function objectWidget(s, path, initial, defs, { legend = true } = {}) {
  const required = new Set(s.required || []);
  const start = initial && typeof initial === "object" ? initial : {};
  const fields = Object.entries(s.properties || {}).map(([name, prop]) => [name, prop,
    widget(prop, [...path, name], name in start ? start[name] : prop.default, defs, { required: required.has(name) })]);
  const box = el("fieldset", { class: "sub-form", "data-path": path.join(".") },
    // the field's name, not its model's class name (NoiseParams)
    legend ? el("legend", { class: "mono" }, String(path[path.length - 1] ?? "")) : null,
    s.description ? el("p", { class: "hint" }, s.description) : null,
    fields.map(([, , w]) => w.node));
  return {
    node: box,
    read: () => {
      const out = {};
      for (const [name, , w] of fields) {
        const v = w.read();
        if (v instanceof Error) return v;
        if (v !== undefined) out[name] = v;
      }
      return out;
    },
  };
}

/** A discriminated union (a trajectory: sinusoid, trapezoid, s_curve): a select of the kinds
 * (and "default" when the field may be left out), and the chosen kind's sub-form. */
function unionWidget(s, path, initial, defs) {
  const key = s.discriminator.propertyName;
  const mapping = s.discriminator.mapping || {};
  const tags = Object.keys(mapping);
  const id = idOf(path);
  const select = el("select", { id, "data-union": path.join(".") },
    el("option", { value: "" }, "default"), tags.map((t) => el("option", { value: t, selected: initial && initial[key] === t }, t)));
  const holder = el("div", { class: "union-form" });
  let current = null;
  const show = () => {
    const tag = select.value;
    if (!tag) { holder.replaceChildren(); current = null; return; }
    const def = resolve({ $ref: mapping[tag] }, defs);
    const props = { ...def.properties };
    delete props[key];  // the select is the discriminator
    const start = initial && initial[key] === tag ? initial : {};
    current = objectWidget({ ...def, properties: props }, path, start, defs, { legend: false });
    holder.replaceChildren(current.node);
  };
  select.addEventListener("change", show);
  show();
  const node = el("div", { class: "param-group", "data-path": path.join(".") },
    frame(path, { ...s, unit: "" }, select), holder);
  return {
    node,
    read: () => {
      if (!current) return undefined;
      const v = current.read();
      return v instanceof Error ? v : { [key]: select.value, ...v };
    },
  };
}

/** A value of one of several types (a number, or the word "free"): a select of the types and
 * the chosen type's input. */
function alternativesWidget(c, path, initial, defs, required) {
  const id = idOf(path);
  const label = (a) => (a.const !== undefined ? JSON.stringify(a.const) : a.type || "value");
  const fits = (a, v) => (a.const !== undefined ? v === a.const : a.type === "number" || a.type === "integer" ? typeof v === "number"
    : a.type === "string" ? typeof v === "string" : a.type === "boolean" ? typeof v === "boolean" : a.type === "array" ? Array.isArray(v)
      : typeof v === "object");
  const select = el("select", { id: `${id}-type`, "aria-label": `type of ${path.join(".")}` },
    c.nullable ? el("option", { value: "" }, "default") : null,
    c.alts.map((a, i) => el("option", { value: String(i), selected: initial != null && fits(a, initial) }, label(a))));
  const holder = el("span", { class: "alt-input" });
  let current = null;
  const show = () => {
    if (select.value === "") { holder.replaceChildren(); current = null; return; }
    const a = c.alts[Number(select.value)];
    if (a.const !== undefined) { holder.replaceChildren(); current = { read: () => a.const }; return; }
    const w = widget(a, path, initial != null && fits(a, initial) ? initial : a.default, defs);
    // the alternative's own input without a second label
    const input = w.node.querySelector("input, select, textarea");
    holder.replaceChildren(input && w.node.classList.contains("param") ? input : w.node);
    current = w;
  };
  select.addEventListener("change", show);
  show();
  return { node: frame(path, c.s, el("span", { class: "alternatives" }, select, holder), { required }),
    read: () => (current ? current.read() : c.nullable ? null : undefined) };
}

/** A list of choices (controllers): one checkbox each. */
function checksWidget(c, path, initial) {
  const chosen = new Set(Array.isArray(initial) ? initial : []);
  const boxes = c.items.enum.map((v) => [v, el("input", { type: "checkbox", value: String(v), checked: chosen.has(v),
    id: `${idOf(path)}-${v}` })]);
  const control = el("span", { class: "checks", id: idOf(path) }, boxes.map(([v, box]) => el("label", { class: "check" }, box, String(v))));
  return { node: frame(path, c.s, control, { wide: true }), read: () => boxes.filter(([, b]) => b.checked).map(([v]) => v) };
}

/** Editable rows, one input (or sub-form) each, with add and remove buttons. */
function rowsEditor(path, initialItems, makeRow, { addLabel = "Add a row" } = {}) {
  const list = el("ol", { class: "rows-editor", "data-path": path.join(".") });
  const rows = [];
  const add = (value) => {
    const w = makeRow(value, rows.length);
    const remove = el("button", { type: "button", class: "btn btn-quiet", "aria-label": "Remove this row" }, "×");
    const li = el("li", {}, w.node, remove);
    const entry = { w, li };
    remove.addEventListener("click", () => { rows.splice(rows.indexOf(entry), 1); li.remove(); list.dispatchEvent(new Event("input", { bubbles: true })); });
    rows.push(entry);
    list.append(li);
  };
  (initialItems || []).forEach(add);
  const more = el("button", { type: "button", class: "btn btn-quiet add-row" }, `+ ${addLabel}`);
  more.addEventListener("click", () => { add(undefined); list.dispatchEvent(new Event("input", { bubbles: true })); });
  return { node: el("div", { class: "rows-box" }, list, more), rows };
}

function listWidget(c, path, initial, required) {
  const integer = c.items.type === "integer", numeric = c.items.type !== "string";
  const editor = rowsEditor(path, Array.isArray(initial) ? initial : [], (value, i) => {
    const input = el("input", { value: value ?? "", "aria-label": `${path.join(".")} item ${i + 1}`, inputmode: numeric ? "decimal" : null });
    return { node: input, read: () => (numeric ? parseNumber(input.value, integer) : input.value.trim() || undefined) };
  }, { addLabel: "Add a value" });
  const read = () => {
    const out = [];
    for (const { w } of editor.rows) {
      const v = w.read();
      if (v instanceof Error) return v;
      if (v !== undefined) out.push(v);
    }
    return out.length || !c.nullable ? out : null;
  };
  return { node: frame(path, c.s, editor.node, { required, wide: true }), read };
}

function rowsWidget(c, path, initial, defs, required) {
  const editor = rowsEditor(path, Array.isArray(initial) ? initial : [], (value, i) =>
    objectWidget(c.items, [...path, String(i)], value || {}, defs, { legend: false }), { addLabel: "Add a row" });
  const read = () => {
    const out = [];
    for (const { w } of editor.rows) {
      const v = w.read();
      if (v instanceof Error) return v;
      out.push(v);
    }
    return out.length || !c.nullable ? out : null;
  };
  return { node: frame(path, c.s, editor.node, { required, wide: true }), read };
}

/** name -> value rows (gains, plant and design overrides; gains per controller: a map of maps). */
function mapWidget(c, path, initial, defs, required) {
  const names = c.s.propertyNames && Array.isArray(c.s.propertyNames.enum) ? c.s.propertyNames.enum : null;
  const valueKind = classify(c.values, defs);
  const start = initial && typeof initial === "object" ? Object.entries(initial) : [];
  const editor = rowsEditor(path, start, (entry, i) => {
    const [k0, v0] = entry || [names ? names[0] : "", undefined];
    const key = names ? el("select", { "aria-label": `${path.join(".")} name ${i + 1}` }, names.map((n) => el("option", { value: n, selected: n === k0 }, n)))
      : el("input", { value: k0, placeholder: "name", "aria-label": `${path.join(".")} name ${i + 1}`, class: "map-key" });
    let value;
    if (valueKind.kind === "map" || valueKind.kind === "object") {
      value = widget(c.values, [...path, String(i)], v0, defs);
    } else {
      // a number or a word (a controller option): a number when the text reads as one
      const input = el("input", { value: v0 ?? "", placeholder: "value", "aria-label": `${path.join(".")} value ${i + 1}`, class: "map-value" });
      const numbersOnly = valueKind.kind === "number";
      value = { node: input, read: () => { const t = input.value.trim(); if (t === "") return undefined; const n = parseNumber(t, false);
        return n instanceof Error ? (numbersOnly ? n : t) : n; } };
    }
    return { node: el("span", { class: "map-row" }, key, el("span", { class: "muted" }, " = "), value.node),
      read: () => { const k = key.value.trim(); const v = value.read(); return v instanceof Error ? v : k && v !== undefined ? [k, v] : undefined; } };
  }, { addLabel: "Add a name and value" });
  const read = () => {
    const out = {};
    for (const { w } of editor.rows) {
      const kv = w.read();
      if (kv instanceof Error) return kv;
      if (kv) out[kv[0]] = kv[1];
    }
    return Object.keys(out).length ? out : c.nullable ? null : out;
  };
  return { node: frame(path, c.s, editor.node, { required, wide: true }), read };
}

function jsonWidget(s, path, initial, required) {
  const id = idOf(path);
  const area = el("textarea", { id, rows: 3, class: "mono", spellcheck: "false", placeholder: "JSON" });
  area.value = initial == null ? "" : JSON.stringify(initial);
  const read = () => {
    const t = area.value.trim();
    if (t === "") return null;
    try { return JSON.parse(t); } catch (err) { return new Error(`not JSON: ${err.message}`); }
  };
  return { node: frame(path, s, area, { required, wide: true }), read };
}

/** The form of a kind's parameters: {node, read()} where read() gives the params to send (only
 * those that differ from the defaults) or throws an Error naming the field that cannot be read. */
export function paramsForm(schema, defaults) {
  const defs = schema.$defs || {};
  const required = new Set(schema.required || []);
  const start = defaults || {};
  const fields = Object.entries(schema.properties || {}).map(([name, prop]) => {
    const initial = name in start ? start[name] : prop.default;
    return [name, initial, widget(prop, [name], initial, defs, { required: required.has(name) })];
  });
  return {
    node: el("div", { class: "params-form" }, fields.map(([, , w]) => w.node)),
    empty: !fields.length,
    read() {
      const out = {};
      for (const [name, initial, w] of fields) {
        const v = w.read();
        if (v instanceof Error) throw new Error(`${name}: ${v.message}`);
        if (v === undefined || (same(v, initial ?? null) && !required.has(name))) continue;
        if (v === null && initial == null) continue;
        out[name] = v;
      }
      return out;
    },
  };
}
