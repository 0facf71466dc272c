// The REST API client the pages share: JSON in and out (or a multipart FormData in), problems
// (RFC 9457) as ApiError.

export class ApiError extends Error {
  constructor(status, problem) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.status = status;
    this.title = problem.title || `HTTP ${status}`;
    this.detail = problem.detail || "";
    this.errors = Array.isArray(problem.errors) ? problem.errors : [];
  }
  /** "Title: detail", the line shown next to a form or file. */
  get text() { return this.detail ? `${this.title}: ${this.detail}` : this.title; }
}

async function problemOf(response) {
  try { return await response.json(); } catch { return { title: response.statusText || `HTTP ${response.status}` }; }
}

// A change made with the session cookie carries the session's CSRF token, which the server set
// in a cookie only pages of this origin can read (double submit; see ddfs.api.access).
const SAFE = new Set(["GET", "HEAD", "OPTIONS"]);
export function csrfToken() {
  const match = document.cookie.match(/(?:^|;\s*)ddfs_csrf=([^;]+)/);
  return match ? decodeURIComponent(match[1]) : "";
}

export async function api(path, { method = "GET", body, query, signal } = {}) {
  let url = path.startsWith("/") ? path : `/api/v1/${path}`;
  if (query) {
    const params = new URLSearchParams();
    for (const [k, v] of Object.entries(query)) {
      if (v === undefined || v === null || v === "") continue;
      // An array is sent as a repeated parameter (channel names may hold commas).
      if (Array.isArray(v)) v.forEach((item) => params.append(k, item)); else params.set(k, v);
    }
    const qs = params.toString();
    if (qs) url += (url.includes("?") ? "&" : "?") + qs;
  }
  const init = { method, signal, headers: { Accept: "application/json" } };
  if (!SAFE.has(method) && csrfToken()) init.headers["X-CSRF-Token"] = csrfToken();
  // a FormData body goes as multipart (the browser writes its Content-Type and boundary); any other as JSON
  if (body instanceof FormData) init.body = body;
  else if (body !== undefined) { init.body = JSON.stringify(body); init.headers["Content-Type"] = "application/json"; }
  let response;
  try { response = await fetch(url, init); }
  catch (err) { if (err.name === "AbortError") throw err; throw new ApiError(0, { title: "Server unreachable", detail: String(err.message || err) }); }
  if (!response.ok) throw new ApiError(response.status, await problemOf(response));
  if (response.status === 204) return null;
  return response.json();
}

/** Upload one file with progress (fetch has no upload progress; XMLHttpRequest has). */
export function uploadWithProgress(url, formData, onProgress) {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open("POST", url);
    xhr.responseType = "json";
    xhr.setRequestHeader("Accept", "application/json");
    if (csrfToken()) xhr.setRequestHeader("X-CSRF-Token", csrfToken());
    xhr.upload.addEventListener("progress", (e) => { if (e.lengthComputable) onProgress(e.loaded / e.total); });
    xhr.addEventListener("load", () => {
      const body = xhr.response || {};
      if (xhr.status >= 200 && xhr.status < 300) resolve(body);
      else reject(new ApiError(xhr.status, body));
    });
    xhr.addEventListener("error", () => reject(new ApiError(0, { title: "Upload failed", detail: "the connection to the server was lost" })));
    xhr.send(formData);
  });
}

/** Element helper: el("td", {class: "num"}, "1.2"). */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") node.className = v;
    else if (k === "dataset") Object.assign(node.dataset, v);
    else if (k.startsWith("on") && typeof v === "function") node.addEventListener(k.slice(2), v);
    else if (v === true) node.setAttribute(k, "");
    else node.setAttribute(k, v);
  }
  for (const c of children.flat(Infinity)) if (c !== undefined && c !== null && c !== false) node.append(c instanceof Node ? c : String(c));
  return node;
}

export function showError(node, err) {
  node.textContent = err instanceof ApiError ? err.text : String(err.message || err);
  node.hidden = false;
}

export function toast(message) {
  const t = document.getElementById("toast");
  if (!t) return;
  t.textContent = message; t.hidden = false;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => { t.hidden = true; }, 3000);
}
