// REST client: JSON in and out, Bearer key from sessionStorage or the signed-in session's cookie
// (writes then carry its CSRF token), 401 asks for a key or a sign-in.
import { t } from "./i18n.js";

// Defined once in prefetch.js (a classic script every page runs first): the key's storage name,
// the page's serial and axis, and the paths of the reads it starts early.
export const shared = window.shimcastPages;
const KEY_STORAGE = shared.keyStorage;

export class ApiError extends Error {
  constructor(status, detail) {
    super(typeof detail === "string" ? detail : `HTTP ${status}`);
    this.status = status;
    this.detail = detail;
  }
}

export function apiKey() {
  return sessionStorage.getItem(KEY_STORAGE) || "";
}

export function setApiKey(key) {
  if (key) sessionStorage.setItem(KEY_STORAGE, key);
  else sessionStorage.removeItem(KEY_STORAGE);
  window.dispatchEvent(new CustomEvent("shimcast:key"));
}

export function authHeaders() {
  const key = apiKey();
  return key ? { Authorization: `Bearer ${key}` } : {};
}

/** The signed-in session's CSRF token (its readable cookie), "" without a session. */
export function csrfToken() {
  const found = document.cookie.split("; ").find((c) => c.startsWith("shimcast_csrf="));
  return found ? decodeURIComponent(found.slice("shimcast_csrf=".length)) : "";
}

function writeHeaders(method) {
  if (method === "GET" || apiKey()) return {};
  const token = csrfToken();
  return token ? { "X-CSRF-Token": token } : {};
}

const unauthorisedListeners = [];
export function onUnauthorised(listener) {
  unauthorisedListeners.push(listener);
}

export async function api(path, { method = "GET", body, signal } = {}) {
  const headers = { Accept: "application/json", ...authHeaders(), ...writeHeaders(method) };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const early = method === "GET" && window.shimcastPrefetch ? window.shimcastPrefetch[path] : null;
  if (early) delete window.shimcastPrefetch[path];
  const response = (early && (await early)) ||
    (await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body), signal }));
  if (response.status === 204) return null;
  let payload = null;
  const text = await response.text();
  if (text) {
    try {
      payload = JSON.parse(text);
    } catch {
      payload = text;
    }
  }
  if (!response.ok) {
    const detail = payload && payload.detail !== undefined ? payload.detail : payload;
    if (response.status === 401) unauthorisedListeners.forEach((fn) => fn(method, detail));
    throw new ApiError(response.status, detail);
  }
  return payload;
}

// Which optional parts of the API this server has (the alerts API may not be deployed yet);
// asked once so that absent endpoints never produce failed requests in the console.
let featuresPromise = null;
export function features() {
  if (!featuresPromise && shared.features) featuresPromise = Promise.resolve(shared.features);
  if (!featuresPromise) {
    const early = window.shimcastPrefetch?.[shared.featuresPath];
    if (early) delete window.shimcastPrefetch[shared.featuresPath];
    featuresPromise = (early || fetch(shared.featuresPath, { headers: { Accept: "application/json" } }))
      .then((r) => (r.ok ? r.json() : {}))
      .catch(() => ({}));
  }
  return featuresPromise;
}

/**
 * The error in words. With ``form``, a 422's fields are named by their labels in that form
 * ("Lead (mm): …", not "lead_mm: …"): the control whose ``data-field`` or ``name`` is the API
 * field, else the field's path as the API gives it.
 */
export function describeError(error, form = null) {
  if (!(error instanceof ApiError)) return String(error && error.message ? error.message : error);
  if (error.status === 401) return t("error.401", { detail: error.message });
  if (error.status === 403) return t("error.403", { detail: error.message });
  if (Array.isArray(error.detail)) {
    return error.detail.map((d) => `${fieldLabel(d.loc || [], form)}: ${d.msg}`).join("; ");
  }
  return error.message;
}

function fieldLabel(loc, form) {
  const path = loc.slice(1); // "body", "query", … first
  const name = path[path.length - 1];
  // A nested field ("axes.C.execution", or an item of it: "….running_values.0") is named by the
  // control whose data-field is its path, or the nearest enclosing path; its data-label, if it
  // has one, says which of several alike it is ("Axis C · Execution state").
  for (let n = path.length; form && n > 1; n--) {
    const control = form.querySelector(`[data-field="${CSS.escape(path.slice(0, n).join("."))}"]`);
    if (control) return control.dataset.label || labelText(control) || path.join(".");
  }
  if (form && typeof name === "string") {
    const quoted = CSS.escape(name);
    const control = form.querySelector(`[data-field="${quoted}"], [name="${quoted}"]`);
    const text = control ? control.dataset.label || labelText(control) : "";
    if (text) return text;
  }
  return path.join(".");
}

function labelText(control) {
  const label = control.labels?.[0];
  if (!label) return "";
  const copy = label.cloneNode(true);
  for (const tag of copy.querySelectorAll(".default-tag")) tag.remove();
  return copy.textContent.replace(/\s+/g, " ").trim();
}

/**
 * ``load`` wrapped so that an answer overtaken by a later call's is dropped: the wrapper resolves
 * to ``{ value }`` for the newest call and to null for one a later call has superseded (a sign-in's
 * re-read still on its way when a write's re-read has come back must not be drawn over it).
 */
export function newestOnly(load) {
  let calls = 0;
  return async (...args) => {
    const mine = ++calls;
    const value = await load(...args);
    return mine === calls ? { value } : null;
  };
}

export const enc = encodeURIComponent;
