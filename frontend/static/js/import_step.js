// The import step of one dropped file: the file's first lines as text and, beside them, what an
// upload would store (channel names, SI units, first values), with every import setting as a form
// field (delimiter, decimal separator, encoding, lines to skip, comment prefix, header and units
// rows, column names and units, the time column or a sample rate, the FRF layout, a frequency
// grid). The server proposes all of it (POST /api/v1/datasets/proposal); a changed field is sent
// back as a given setting and the preview follows. Upload sends the settings changed here (the
// others the server detects again, the same way); "Save as recipe" stores them under a name for
// the next files of the same export.

import { api, el } from "./api.js";
import { fetchProposal } from "./kind_proposal.js";
import { renderTable } from "./tables.js";

const DELIMITERS = { ",": "comma ,", ";": "semicolon ;", "\t": "tab", "|": "vertical bar |", " ": "spaces" };
const CHOICES = {
  decimal: { ".": "point .", ",": "comma ," },
  frf_layout: { re_im: "Re / Im pairs", mag_phase: "magnitude / phase pairs" },
  magnitude: { linear: "linear", db: "dB (20 log10)" },
  phase_unit: { deg: "degrees", rad: "radians" },
  axis: { y1: "y1", y2: "y2" },
};
const LABELS = {
  encoding: "Encoding", delimiter: "Delimiter", decimal: "Decimal separator", skip_lines: "Lines to skip", comment_prefix: "Comment prefix",
  header: "Header row", units_row: "Units row", time_column: "Time column", sample_rate: "Sample rate (Hz)", time_start: "Time start (s)",
  frf_layout: "FRF layout", magnitude: "Magnitude", phase_unit: "Phase unit", frequency_start: "Frequency start (Hz)",
  frequency_step: "Frequency step (Hz)", group: "TDMS group", axis: "Axis (file without an axis column)",
};
const ENCODINGS = ["utf-8", "utf-8-sig", "cp1252", "latin-1", "utf-16", "utf-16-le", "utf-16-be"];
// Values that belong to one file, not to its export: a recipe keeps them only where they were set.
const PER_FILE = new Set(["sample_rate", "time_start", "frequency_start", "frequency_step"]);
const DEBOUNCE_MS = 250;

function lineClass(p, n) {
  if (p.header_line && n === p.header_line) return "line-header";
  if (p.header_line && p.settings.units_row && n === p.header_line + 1) return "line-units";
  if (p.data_line && n >= p.data_line) return "line-data";
  return "line-skipped";
}

function linesView(p) {
  if (!p.lines.length) return el("p", { class: "muted" }, p.complete ? "A binary file: its contents are shown as the table." : "Read whole at the upload.");
  const rows = p.lines.map((text, i) => el("span", { class: `line ${lineClass(p, i + 1)}` },
    el("span", { class: "line-no" }, String(i + 1)), text === "" ? " " : text));
  return el("pre", { class: "file-lines", "aria-label": "The file's first lines" }, rows);
}

function storedView(p) {
  if (!p.columns.length) return el("p", { class: "muted" }, "No table yet: choose the kind or the settings.");
  const columns = p.columns.map((c, j) => ({ key: j, label: c.name, unit: c.unit, num: true, format: (v, r) => r.text[j] }));
  const rows = p.rows.map((values, i) => ({ ...values, text: p.rows_text[i] }));
  return renderTable(columns, rows, { csvName: "import-preview" });
}

/** The import step for ``file`` in the upload list's ``item``; resolves when uploaded or removed. */
export function importStep({ file, item, kinds, recipe, upload, remove, t0 }) {
  const given = {};
  let kind = "";
  let proposal = null;
  let timer = null;
  let asked = 0;
  const body = item.querySelector(".body");
  const kindSelect = el("select", { class: "confirm-kind", "aria-label": `kind of ${file.name}` },
    el("option", { value: "" }, "— choose —"), Object.keys(kinds).map((k) => el("option", { value: k }, k)));
  const reason = el("p", { class: "hint proposal" });
  const fields = el("div", { class: "import-fields row" });
  const columnsBox = el("div", { class: "import-columns" });
  const linesBox = el("div", { class: "import-lines" });
  const storedBox = el("div", { class: "import-stored" });
  const problem = el("p", { class: "error", role: "alert", hidden: true });
  const warnings = el("ul", { class: "warnings", hidden: true });
  const go = el("button", { type: "button", class: "btn btn-primary", disabled: true }, "Upload");
  const drop = el("button", { type: "button", class: "btn btn-quiet" }, "Remove");
  const recipeName = el("input", { class: "recipe-name", placeholder: "recipe name", "aria-label": `recipe name for ${file.name}`, autocomplete: "off" });
  const saveRecipe = el("button", { type: "button", class: "btn" }, "Save as recipe");
  const recipeStatus = el("span", { class: "status" });
  body.replaceChildren(el("p", { class: "muted loading" }, "asking the server what it makes of the file…"));
  const step = el("div", { class: "import-step" },
    el("div", { class: "confirm row" }, el("label", {}, "Kind", kindSelect), reason),
    fields, columnsBox,
    el("div", { class: "import-preview" }, el("div", {}, el("h3", {}, "First lines of the file"), linesBox),
      el("div", {}, el("h3", {}, "What will be stored (SI)"), storedBox)),
    problem, warnings,
    el("div", { class: "actions" }, go, recipeName, saveRecipe, recipeStatus, drop));

  function setGiven(key, value) { given[key] = value; refresh(); }

  function field(key, value, detected) {
    const label = el("label", { class: detected ? "detected" : "given", "data-setting": key }, LABELS[key] || key);
    let input;
    const named = (proposal.choices || {})[key];  // values the file itself names (a TDMS file's groups)
    if (key === "delimiter") input = select(DELIMITERS, value);
    else if (CHOICES[key]) input = select(CHOICES[key], value);
    else if (named && named.length) input = select(Object.fromEntries(named.map((v) => [v, v])), value);
    else if (key === "header" || key === "units_row") input = el("input", { type: "checkbox", checked: Boolean(value) });
    else if (key === "time_column") {
      input = el("select", {}, el("option", { value: "" }, "none: from the sample rate"),
        (proposal.settings.columns || []).map((c, j) => el("option", { value: String(j), selected: value === j }, `${j + 1}: ${c.name}`)));
    } else if (["skip_lines", "sample_rate", "time_start", "frequency_start", "frequency_step"].includes(key)) {
      input = el("input", { type: "number", step: "any", min: key === "skip_lines" ? "0" : null, value: value ?? "", inputmode: "decimal" });
    } else {
      input = el("input", { value: value ?? "", list: key === "encoding" ? "import-encodings" : null, autocomplete: "off", size: 8 });
    }
    input.name = key;
    input.addEventListener("change", () => setGiven(key, readField(key, input)));
    label.append(input, el("span", { class: "badge" }, detected ? "detected" : "set"));
    return label;
  }

  function select(options, value) {
    return el("select", {}, Object.entries(options).map(([v, text]) => el("option", { value: v, selected: v === value }, text)));
  }

  function readField(key, input) {
    if (input.type === "checkbox") return input.checked;
    const raw = input.value.trim();
    if (key === "time_column") return raw === "" ? null : Number(raw);
    if (input.type === "number") return raw === "" ? null : Number(raw);
    return key === "delimiter" ? input.value : raw;
  }

  function columnsTable(p) {
    const columns = p.settings.columns;
    if (!columns) return el("div");
    const detected = p.detected.includes("columns");
    const inputs = columns.map((c, j) => ({
      name: el("input", { value: c.name, "aria-label": `name of column ${j + 1}`, class: "column-name", "data-column": String(j) }),
      unit: el("input", { value: c.unit, "aria-label": `unit of column ${j + 1}`, class: "column-unit", size: 6 }),
    }));
    const save = () => setGiven("columns", inputs.map((i) => ({ name: i.name.value.trim(), unit: i.unit.value.trim() })));
    inputs.forEach((i) => { i.name.addEventListener("change", save); i.unit.addEventListener("change", save); });
    return el("details", { class: "column-settings", open: true },
      el("summary", {}, `Columns (${columns.length}) `, el("span", { class: "badge" }, detected ? "detected" : "set")),
      el("table", { class: "data" }, el("thead", {}, el("tr", {}, el("th", {}, "#"), el("th", {}, "Name"), el("th", {}, "Unit"))),
        el("tbody", {}, inputs.map((i, j) => el("tr", {}, el("td", { class: "num" }, String(j + 1)), el("td", {}, i.name), el("td", {}, i.unit))))));
  }

  function show(p) {
    if (!proposal) body.replaceChildren(step);  // the step appears with its first proposal
    proposal = p;
    if (!kind && p.kind) kindSelect.value = p.kind;
    item.dataset.proposed = item.dataset.proposed ?? (p.kind || "");
    reason.textContent = kind ? `Read as ${kind}.`
      : p.kind ? `Proposed from ${p.kind_reason}. Confirm or choose another kind.` : `No kind proposed: ${p.kind_reason}. Choose one.`;
    fields.replaceChildren(...Object.entries(p.settings).filter(([k]) => k !== "columns").map(([k, v]) => field(k, v, p.detected.includes(k))),
      el("datalist", { id: "import-encodings" }, ENCODINGS.map((e) => el("option", { value: e }))));
    columnsBox.replaceChildren(columnsTable(p));
    linesBox.replaceChildren(linesView(p));
    storedBox.replaceChildren(storedView(p));
    problem.hidden = !p.problem;
    problem.textContent = p.problem ? `${p.problem.title}: ${p.problem.detail}` : "";
    warnings.hidden = !p.warnings.length;
    warnings.replaceChildren(...p.warnings.map((w) => el("li", {}, w)));
    go.disabled = !kindSelect.value;
    item.dataset.state = "confirm";
    if (t0 !== undefined && !item.dataset.previewMs) item.dataset.previewMs = String(Math.round(performance.now() - t0));
  }

  async function refresh() {
    clearTimeout(timer);
    timer = setTimeout(async () => {
      const mine = ++asked;
      item.dataset.state = "proposing";
      try {
        const p = await fetchProposal(file, { kind: kind || kindSelect.value, settings: given, recipe });
        if (mine === asked) show(p);
      } catch (err) {
        if (mine !== asked) return;
        if (!proposal) body.replaceChildren(step);
        item.dataset.state = "confirm";
        reason.textContent = "No kind proposed. Choose one.";
        problem.hidden = false;
        problem.textContent = `The server could not read it: ${err.text || err.message}`;
      }
    }, proposal ? DEBOUNCE_MS : 0);
  }

  kindSelect.addEventListener("change", () => { kind = kindSelect.value; go.disabled = !kind; refresh(); });
  saveRecipe.addEventListener("click", async () => {
    const name = recipeName.value.trim();
    if (!name || !proposal) { recipeStatus.textContent = "name the recipe first"; recipeStatus.className = "status error"; return; }
    const settings = Object.fromEntries(Object.entries(proposal.settings).filter(([k]) => !PER_FILE.has(k) || k in given));
    const wanted = kindSelect.value || null;
    try {
      const found = (await api("recipes", { query: { limit: 500 } })).items.find((r) => r.name === name);
      const saved = found ? await api(`recipes/${found.id}`, { method: "PATCH", body: { settings, kind: wanted } })
        : await api("recipes", { method: "POST", body: { name, kind: wanted, settings } });
      recipeStatus.textContent = `saved as ${saved.name}, revision ${saved.revision}`;
      recipeStatus.className = "status ok";
      document.dispatchEvent(new CustomEvent("recipes-changed"));
    } catch (err) { recipeStatus.textContent = err.text || err.message; recipeStatus.className = "status error"; }
  });

  refresh();
  return new Promise((resolve) => {
    go.addEventListener("click", () => upload({ kind: kindSelect.value, settings: { ...given }, recipe }).then(resolve));
    drop.addEventListener("click", () => { remove(); resolve(); });
  });
}
