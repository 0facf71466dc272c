// The paper page: the tables and figures /paper/views.json built on the server, drawn by the one
// renderer (views.js). Nothing is computed here.

import { api, el } from "./api.js";
import { renderViews } from "./views.js";

const box = document.getElementById("paper-views");
const status = document.getElementById("paper-status");
api("/paper/views.json")
  .then(async (views) => { await renderViews(box, views, { name: "paper" }); status.textContent = "Ready."; status.dataset.state = "ready"; })
  .catch((err) => { status.textContent = ""; box.append(el("p", { class: "error" }, `Cannot show the paper tables: ${err.text || err.message || err}`)); });
