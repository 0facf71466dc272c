// The dataset kind a dropped file most likely holds, read from its first 64 KiB in the browser:
// the function type of a UFF dataset 58, the channel names of a CSV or TDMS file, the shape of an
// FRF text file. Only a proposal: the upload form shows it with its reason and the user confirms
// or picks another kind; the server's parser decides what the file really holds.

const HEAD_BYTES = 65536;
// UFF 58 record 6, field 1 (function type): the kind that holds it, or null when none does.
const UFF_FUNCTION = { 1: ["time response", null], 4: ["frequency response function", "frf"] };
const UNIT_SUFFIX = /\s*[[(][^\])]*[\])]\s*$/;

function uffProposal(text, filename) {
  const lines = text.split(/\r?\n/);
  for (let i = 0; i + 7 < lines.length; i++) {
    if (lines[i].trim() !== "-1" || !/^\s*58b?\b/.test(lines[i + 1])) continue;
    const type = parseInt(lines[i + 7].trim().split(/\s+/)[0], 10);
    const [what, kind] = UFF_FUNCTION[type] || [`function type ${type}`, null];
    if (type === 1) {
      // A time record is a hammer test or a sweep; the file name is the only hint here.
      const hammer = /hammer|impact|tap/i.test(filename);
      return { kind: hammer ? "hammer" : "sweep_sine", reason: `UFF 58, function type 1 (${what})${hammer ? " and the file name" : ""}` };
    }
    return { kind, reason: kind ? `UFF 58, function type ${type} (${what})` : `UFF 58, function type ${type} (${what}): no dataset kind holds it` };
  }
  return { kind: null, reason: "a UFF file without a dataset 58 header in its first 64 KiB" };
}

function headerNames(text) {
  const line = text.split(/\r?\n/).find((l) => l.trim() !== "" && !l.startsWith("#")) || "";
  const sep = [",", ";", "\t"].reduce((best, s) => (line.split(s).length > line.split(best).length ? s : best), ",");
  return line.split(sep).map((n) => n.replace(/^"|"$/g, "").replace(UNIT_SUFFIX, "").trim()).filter(Boolean);
}

function tdmsNames(text) {
  // TDMS object paths are stored as text: /'group'/'channel'.
  return [...text.matchAll(/\/'[^']*'\/'([^']+)'/g)].map((m) => m[1]);
}

/** The kind whose required columns the names hold, preferring the one that requires the most. */
export function kindFromNames(names, kinds, filename = "") {
  const have = new Set(names.map((n) => n.toLowerCase()));
  const pairs = names.filter((n) => /_re$/i.test(n) && have.has(`${n.slice(0, -3)}_im`.toLowerCase()));
  let best = null;
  for (const k of Object.values(kinds)) {
    const required = k.required.map((c) => c.toLowerCase());
    // Raw friction runs may carry position instead of velocity (velocity is derived from it).
    const ok = required.every((c) => have.has(c) || (k.name === "friction" && c === "velocity" && have.has("position")));
    if (!ok || (k.name === "frf" && !pairs.length)) continue;
    if (!best || required.length > best.required.length) best = k;
  }
  if (best && best.name === "hammer" && /sweep|chirp|sine/i.test(filename)) best = kinds.sweep_sine || best;
  const shown = names.slice(0, 6).join(", ") + (names.length > 6 ? ", …" : "");
  return best ? { kind: best.name, reason: `its columns ${shown}` } : { kind: null, reason: `no kind's columns match ${shown || "(no header)"}` };
}

export async function proposeKind(file, kinds) {
  const name = file.name.toLowerCase();
  const text = new TextDecoder("latin1").decode(await file.slice(0, HEAD_BYTES).arrayBuffer());
  if (/\.(uff|unv)$/.test(name) || /^\s*-1\s*\r?\n\s*58b?\b/m.test(text)) return uffProposal(text, file.name);
  if (name.endsWith(".tdms") || text.startsWith("TDSm")) {
    const p = kindFromNames(tdmsNames(text), kinds, file.name);
    return { ...p, reason: `TDMS: ${p.reason.replace("its columns", "its channels")}` };
  }
  if (name.endsWith(".mat")) return { kind: null, reason: "a MATLAB file: its variables are read on the server" };
  const first = text.split(/\r?\n/).find((l) => l.trim() !== "") || "";
  if (/^\s*\(?[-+]?[\d.]+(e[-+]?\d+)?[-+][\d.]+(e[-+]?\d+)?j\)?\s*$/i.test(first)) return { kind: "frf", reason: "one complex value per line (an FRF text file; set meta.frequency_step)" };
  return kindFromNames(headerNames(text), kinds, file.name);
}
