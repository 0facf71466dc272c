// Tokens page: list, create (the secret is shown once) and revoke API tokens via /api/v1/tokens.
import { api, el, showError } from "./api.js";

const form = document.getElementById("token-form");
const formError = document.getElementById("token-error");
const tableError = document.getElementById("tokens-error");
const body = document.querySelector("#tokens-table tbody");

const when = (iso) => (iso ? new Date(iso).toLocaleString() : "never");

async function revoke(token) {
  tableError.hidden = true;
  try { await api(`tokens/${token.id}`, { method: "DELETE" }); await load(); }
  catch (err) { showError(tableError, err); }
}

async function load() {
  let tokens;
  try { tokens = await api("tokens"); }
  catch (err) { showError(tableError, err); return; }
  body.replaceChildren(...tokens.map((t) => el("tr", {},
    el("td", { class: "num" }, t.id), el("td", {}, t.user), el("td", {}, t.label), el("td", {}, t.scope),
    el("td", {}, el("code", {}, `${t.prefix}…`)), el("td", {}, when(t.created_at)), el("td", {}, when(t.last_used_at)),
    el("td", {}, t.revoked_at ? `revoked ${when(t.revoked_at)}` : "active"),
    el("td", {}, t.revoked_at ? "" : el("button", { type: "button", class: "btn", onclick: () => revoke(t) }, "Revoke")),
  )));
}

form.addEventListener("submit", async (event) => {
  event.preventDefault();
  formError.hidden = true;
  const data = new FormData(form);
  try {
    const created = await api("tokens", { method: "POST", body: { scope: data.get("scope"), label: data.get("label") || "" } });
    document.getElementById("token-secret").textContent = created.token;
    document.getElementById("token-created").hidden = false;
    form.reset();
    await load();
  } catch (err) {
    showError(formError, err);
  }
});

load();
