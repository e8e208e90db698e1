// The latest readings of the axis page with their flags, and void / unvoid where the server has
// it: a reading entered by mistake (a unit slip) stays stored and audited but leaves the estimate.
import { api, describeError, enc } from "./api.js";
import { U, base, reads } from "./axis-page.js";
import { FUTURE_SLACK_MS } from "./axis-header.js";
import { fmtDateTime, html, joinHtml, setHtml } from "./format.js";
import { t } from "./i18n.js";
import { ensureKey, notify } from "./shell.js";

/** A reading's method in words (the method's own name where there is no text for it). */
export function methodLabel(method) {
  const key = `method.${method}`;
  return t(key) === key ? method : t(key);
}

/** The latest readings into ``state.readings`` (``state.readingsError`` when that failed). */
export async function loadReadings(state) {
  try {
    state.readings = (await api(reads.readings)).items;
    state.readingsError = null;
  } catch (error) {
    state.readingsError = error;
  }
}

/** The table from ``state.readings`` (or why they could not be loaded). */
export function renderReadings(state) {
  const body = document.getElementById("readings");
  if (state.readingsError) {
    setHtml(body, html`<p class="muted">${describeError(state.readingsError)}</p>`);
    return;
  }
  const items = state.readings;
  if (!items) return; // not loaded yet
  if (!items.length) {
    setHtml(body, html`<p class="muted" data-testid="readings-empty">${t("readings.none")}</p>`);
    return;
  }
  const u = U();
  const canVoid = state.available?.reading_void;
  setHtml(body, html`<div class="table-wrap"><table class="readings">
    <thead><tr><th scope="col">${t("readings.when")}</th><th scope="col" class="num">${t("readings.value", { unit: u.name })}</th>
      <th scope="col">${t("readings.method")}</th><th scope="col">${t("readings.flags")}</th>${canVoid ? html`<th scope="col"><span class="visually-hidden">${t("readings.actions")}</span></th>` : ""}</tr></thead>
    <tbody>${items.map((m) => html`<tr data-reading-id="${m.id}" class="${m.void ? "void" : ""}">
      <td>${fmtDateTime(m.measured_at)}</td><td class="num">${u.angle(m.backlash_deg)}</td><td>${methodLabel(m.method)}</td>
      <td>${readingFlagsHtml(m)}</td>
      ${canVoid ? html`<td class="nowrap">${m.void
        ? html`<button type="button" class="secondary" data-unvoid="${m.id}">${t("readings.unvoid")}</button>`
        : html`<input type="text" class="void-reason" data-reason-for="${m.id}" maxlength="500" placeholder="${t("readings.reason")}"
            aria-label="${t("readings.reason_for", { when: fmtDateTime(m.measured_at) })}">
          <button type="button" class="secondary" data-void="${m.id}">${t("readings.void")}</button>`}</td>` : ""}
    </tr>`)}</tbody></table></div>
    <p class="form-msg" id="readings-msg" role="status" aria-live="polite"></p>`);
}

function readingFlagsHtml(m) {
  const flags = [];
  if (m.void) flags.push(html`<span class="chip unknown" title="${m.void_reason || ""}">${t("readings.is_void")}</span>`);
  if (Date.parse(m.measured_at) > Date.now() + FUTURE_SLACK_MS) {
    flags.push(html`<span class="chip sev-major" data-testid="future-reading" title="${t("reading.future.title")}">${t("reading.future")}</span>`);
  }
  if (m.suspect) flags.push(html`<span class="chip sev-warning">${t("trend.suspect")}</span>`);
  return joinHtml(flags, " ");
}

/** Void and unvoid, bound once on the table's container; ``onChange`` after a write. */
export function mountReadings(state, { onChange }) {
  const body = document.getElementById("readings");
  body.addEventListener("click", async (event) => {
    const button = event.target.closest("button[data-void], button[data-unvoid]");
    if (!button) return;
    const voiding = "void" in button.dataset;
    const id = voiding ? button.dataset.void : button.dataset.unvoid;
    const reason = body.querySelector(`[data-reason-for="${id}"]`)?.value.trim() || "";
    const msg = document.getElementById("readings-msg");
    if (voiding && !reason) {
      msg.className = "form-msg error";
      msg.textContent = t("readings.reason_missing");
      body.querySelector(`[data-reason-for="${id}"]`).focus();
      return;
    }
    if (!(await ensureKey(t("readings.needs_key")))) return;
    button.disabled = true;
    try {
      await api(`${base}/backlash/${enc(id)}/${voiding ? "void" : "unvoid"}`, { method: "POST", body: voiding ? { reason } : {} });
      notify(t(voiding ? "readings.voided" : "readings.unvoided"));
      await Promise.all([loadReadings(state).then(() => renderReadings(state)), onChange()]);
    } catch (error) {
      button.disabled = false;
      msg.className = "form-msg error";
      msg.textContent = describeError(error);
    }
  });
}
