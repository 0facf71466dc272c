// The "Sign out" button of the top bar (present only while signed in).
import { api, toast } from "./api.js";

const button = document.getElementById("sign-out");
if (button) {
  button.addEventListener("click", async () => {
    try { await api("auth/logout", { method: "POST" }); window.location.assign("/login"); }
    catch (err) { toast(err.text || String(err)); }
  });
}
