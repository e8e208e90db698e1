// The UI's language: one message catalog (messages.js), the chosen language, the formatting
// locale. Numbers and dates follow the browser's locale for that language (de-CH, en-GB, …), so
// the 24-hour clock, decimal comma and date order come from Intl, not from our strings.
import { MESSAGES } from "./messages.js";

const LANG_STORAGE = "shimcast.lang";
export const LANGUAGES = { en: "English", de: "Deutsch" };

function browserLocales() {
  return navigator.languages && navigator.languages.length ? navigator.languages : [navigator.language || "en"];
}

let chosen = null;
/** The UI language: the stored choice, else the browser's first language we have, else English.
 *  Found once per page (every message asks for it; ``setLang`` reloads the page). */
export function lang() {
  chosen ??= findLang();
  return chosen;
}

function findLang() {
  const stored = localStorage.getItem(LANG_STORAGE);
  if (stored && MESSAGES[stored]) return stored;
  for (const l of browserLocales()) {
    const base = l.slice(0, 2).toLowerCase();
    if (MESSAGES[base]) return base;
  }
  return "en";
}

/** The formatting locale: the browser's locale of the UI language (e.g. de-AT), else the language. */
export function locale() {
  const l = lang();
  return browserLocales().find((x) => x.toLowerCase().startsWith(l)) || l;
}

export function setLang(value) {
  localStorage.setItem(LANG_STORAGE, MESSAGES[value] ? value : "en");
  // Every string, formatter and chart is rebuilt: a reload is the honest way to do that.
  location.reload();
}

const plural = new Map();
function pluralRule(l) {
  if (!plural.has(l)) plural.set(l, new Intl.PluralRules(l));
  return plural.get(l);
}

/**
 * The message ``key`` in the UI language with ``{name}`` placeholders filled from ``vars``.
 * A message may be {one, other}: chosen by ``vars.n``. Falls back to English, then the key.
 */
export function t(key, vars = {}) {
  const l = lang();
  let message = MESSAGES[l][key] ?? MESSAGES.en[key];
  if (message === undefined) return key;
  if (typeof message === "object") {
    message = message[pluralRule(l).select(Number(vars.n ?? 0))] ?? message.other;
  }
  return message.replace(/\{(\w+)\}/g, (m, name) => (name in vars ? String(vars[name]) : m));
}

/** Translate the static page: textContent of [data-i18n], and data-i18n-<attr> attributes. */
export function translatePage(root = document) {
  document.documentElement.lang = lang();
  for (const el of root.querySelectorAll("[data-i18n]")) el.textContent = t(el.dataset.i18n);
  for (const el of root.querySelectorAll("*")) {
    for (const name of el.getAttributeNames()) {
      if (name.startsWith("data-i18n-")) el.setAttribute(name.slice(10), t(el.getAttribute(name)));
    }
  }
}
