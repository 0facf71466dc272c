// frf_estimate: the job stores its FRFs as a new frf dataset; link to it (its page draws the
// Bode plot with coherence) and show the rest of the result as tables.

import { el } from "../api.js";
import { renderGeneric } from "./generic.js";

export async function render(container, job) {
  const outs = job.output_dataset_ids || [];
  if (outs.length) {
    container.append(el("p", {}, "Estimated FRFs: ", ...outs.map((d, i) => [i ? ", " : "", el("a", { href: `/datasets/${d}` }, `dataset ${d} (Bode plot and coherence)`)]).flat()));
  }
  renderGeneric(container, job.result, { name: `job-${job.id}` });
}
