// A dataset's channels in a table cell: the count and the first few names, the rest behind a
// <details> (an FRF dataset has dozens of channels; listing them all made rows 40 lines tall).

import { el } from "./api.js";

const SHOWN = 4;

export function channelsCell(channels) {
  const names = channels.map((c) => c.name);
  const head = `${names.length} channel${names.length === 1 ? "" : "s"}`;
  if (names.length <= SHOWN) return el("span", { class: "channels" }, `${head}: ${names.join(", ")}`);
  return el("details", { class: "channels" },
    el("summary", {}, `${head}: ${names.slice(0, SHOWN).join(", ")}, …`),
    el("span", { class: "mono" }, names.join(", ")));
}
