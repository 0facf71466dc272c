// Sign-in form: POST /api/v1/auth/login sets the session cookies, then back to the page asked for.
import { api, showError } from "./api.js";

const form = document.getElementById("login-form");
const error = document.getElementById("login-error");

// Only a path on this server (the server checked it too): never an open redirect.
function nextPath() {
  const next = form.dataset.next || "/";
  return next.startsWith("/") && !next.startsWith("//") ? next : "/";
}

form.addEventListener("submit", async (event) => {
  event.preventDefault();
  error.hidden = true;
  const data = new FormData(form);
  try {
    await api("auth/login", { method: "POST", body: { name: data.get("name"), password: data.get("password") } });
    window.location.assign(nextPath());
  } catch (err) {
    showError(error, err);
  }
});
