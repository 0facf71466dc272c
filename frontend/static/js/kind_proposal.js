// What an upload would make of a dropped file, asked of the server (POST /api/v1/datasets/proposal):
// it reads the file's first MiB with the readers, settings and checks of the upload itself (one
// CSV header, unit and delimiter parser, on the server), and answers with the kind proposed and
// why, every import setting (detected or given), the first lines and the first rows as they would
// be stored. A binary file of up to 16 MiB is sent whole: its preview needs all of it.

import { api } from "./api.js";

export const PREVIEW_BYTES = 1 << 20;
const WHOLE_BINARY_BYTES = 16 << 20;
const BINARY = /\.(tdms|uff|unv|uf|mat)$/i;

/** The server's proposal for ``file`` under the kind, the recipe and the settings chosen so far. */
export async function fetchProposal(file, { kind = "", settings = null, recipe = "" } = {}) {
  const whole = BINARY.test(file.name) && file.size <= WHOLE_BINARY_BYTES;
  const form = new FormData();
  form.append("file", whole ? file : file.slice(0, PREVIEW_BYTES), file.name);
  form.append("size", String(file.size));
  if (kind) form.append("kind", kind);
  if (recipe) form.append("recipe", recipe);
  if (settings && Object.keys(settings).length) form.append("settings", JSON.stringify(settings));
  return api("datasets/proposal", { method: "POST", body: form });
}

