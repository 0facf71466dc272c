// Result renderers, one module per job kind, with a generic fallback (tables of the JSON).
// A renderer is `async (container, job) => void`; add a kind by adding a line here.

import { renderGeneric } from "./generic.js";

const RENDERERS = {
  modal_analysis: () => import("./modal_analysis.js"),
  friction_fit: () => import("./friction_fit.js"),
  modal_extract: () => import("./modal_extract.js"),
  frf_estimate: () => import("./frf_estimate.js"),
};

export async function renderResult(container, job) {
  container.replaceChildren();
  const load = RENDERERS[job.kind];
  if (load) {
    const mod = await load();
    await mod.render(container, job);
  } else {
    renderGeneric(container, job.result);
  }
}
