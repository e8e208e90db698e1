// Alert lists with acknowledge buttons, shared by the head and axis pages. The text is built
// from the alert's rule and details, so it follows the viewer's language and unit.
import { api, describeError, enc, shared } from "./api.js";
import { angleUnit, fmtDate, fmtDateTime, fmtRelative, html, insertHtml, num, setHtml, setHtmlKeepingInput, severityChipHtml } from "./format.js";
import { t } from "./i18n.js";
import { ensureKey, notify } from "./shell.js";

export async function loadAlerts({ serial, axis, limit = 20 }) {
  return api(shared.alertsPath({ serial, axis, limit }));
}

/** Load and draw a page's alert list; ``query`` narrows it (serial, axis). */
export async function refreshAlertList(list, available, query, renderOptions) {
  if (!available) {
    setHtml(list, html`<li class="muted">${t("alerts.unavailable")}</li>`);
    return;
  }
  try {
    const page = await loadAlerts({ ...query, limit: 20 });
    // Drawn after ``after`` (the jobs list): an alert answered by a job then says so.
    if (renderOptions?.after) await renderOptions.after.catch(() => {});
    renderOptions?.onItems?.(page.items);
    renderAlerts(list, page.items, renderOptions);
  } catch (error) {
    setHtml(list, html`<li class="muted">${describeError(error)}</li>`);
  }
}

/** When a due date is: "now" once it has passed, else the date and how far away. */
function whenDue(iso) {
  if (!iso) return "–";
  return Date.parse(iso) <= Date.now() ? t("due.now") : `${fmtDate(iso)} (${fmtRelative(iso)})`;
}

/** The alert's sentence in the viewer's language and unit; the server's summary if the rule is new. */
export function alertText(alert, U = angleUnit(null)) {
  const d = alert.details || {};
  switch (alert.rule) {
    case "limit_exceeded":
      if (d.backlash_deg === undefined) break;
      return t("alert.limit_exceeded", { value: U.angle(d.backlash_deg), limit: U.angle(d.limit_deg) });
    case "adjustment_due":
      if (!d.due_p50) break;
      return Date.parse(d.due_p50) <= Date.now() ? t("alert.adjustment_due.now")
        : t("alert.adjustment_due", { when: whenDue(d.due_p50) });
    case "adjustment_planned":
      if (!d.due_p10) break;
      return Date.parse(d.due_p10) <= Date.now() ? t("alert.adjustment_planned.now")
        : t("alert.adjustment_planned", { when: whenDue(d.due_p10) });
    case "abnormal_jump":
      if (!d.step_at) break;
      return t("alert.abnormal_jump", { when: fmtDateTime(d.step_at) });
    case "over_preload":
      if (d.share === undefined) break;
      return t("alert.over_preload", { share: num(100 * d.share, 0) });
    case "stale_data":
      return t("alert.stale_data");
    default:
      break;
  }
  return alert.summary || alert.rule;
}

/** "silenced until …" when an active silence covers the alert's axis (``silences``: id → silence). */
function silencedHtml(a, silences) {
  if (!a.silenced) return "";
  const silence = silences?.get(a.silence_id);
  const title = silence
    ? t("silences.marker_title", { until: fmtDateTime(silence.expires_at), who: silence.created_by || "–", reason: silence.reason })
    : t("silences.marker_title_short");
  return html` <span class="chip silenced" data-silenced="${a.silence_id}" title="${title}">${t("silences.marker")}</span>`;
}

/** An escalated alert (planned → due → limit, in place) says what it rose from. */
function escalatedText(a) {
  const from = a.details?.escalated_from;
  if (!from || a.status === "resolved") return "";
  return html` · <span class="escalated" data-escalated-from="${from}">${t("alerts.escalated_from", { rule: ruleName(from) })}</span>`;
}

/** "DSH-0012 C · Plant 2" linking to the axis page. */
function axisLinkHtml(a) {
  return html`<a class="axis-link" href="/heads/${enc(a.serial)}/axes/${enc(a.axis)}">${a.serial} ${a.axis}</a>${a.site ? html` <span class="span">${a.site}</span>` : ""} · `;
}

export function ruleName(rule) {
  return t(`rule.${rule}`) === `rule.${rule}` ? rule : t(`rule.${rule}`);
}

function stateText(a) {
  if (a.status === "resolved") return t("alerts.resolved", { when: fmtDateTime(a.resolved_at) });
  if (a.status === "acknowledged") {
    const by = a.acknowledged_by ? t("alerts.by", { who: a.acknowledged_by }) : "";
    return `${t("alerts.acknowledged", { when: fmtDateTime(a.acknowledged_at) })}${by}`;
  }
  return t("alerts.since", { when: fmtDateTime(a.started_at) });
}

/**
 * Draw ``items`` into ``list``. ``unitFor(alert)`` gives the axis's display unit; ``actions(alert)``
 * may add buttons (``html``) per alert; ``onChange`` runs after an acknowledgement; ``silences``
 * (id → silence) lets the "silenced" marker say until when, by whom and why; ``linkAxis`` starts
 * each line with a link to its axis page (the fleet's alert list).
 * One alert is acknowledged with ``POST /api/v1/alerts/{id}/ack``, several selected ones with one
 * ``POST /api/v1/alerts/ack`` (atomic: all or none).
 */
export function renderAlerts(list, items, { withAxis = false, linkAxis = false, canAck = true, onChange, unitFor, actions, silences } = {}) {
  if (!items.length) {
    setHtml(list, html`<li class="muted">${t("alerts.none")}</li>`);
    return;
  }
  const firing = items.filter((a) => a.status === "firing");
  const bulk = canAck && firing.length > 1
    ? html`<li class="bulk"><label class="nowrap"><input type="checkbox" class="ack-all"> ${t("alerts.select_all")}</label>
        <input type="text" class="ack-note bulk-note" data-keep="bulk-note" placeholder="${t("alerts.note")}"
          aria-label="${t("alerts.bulk_note")}" maxlength="2000">
        <button type="button" class="secondary" data-ack-selected>${t("alerts.ack_selected")}</button></li>`
    : "";
  setHtmlKeepingInput(list, html`${bulk}${items
    .map((a) => {
      const text = alertText(a, unitFor ? unitFor(a) : undefined);
      const ack = a.status === "firing" && canAck
        ? html`<span class="ack">${firing.length > 1 ? html`<input type="checkbox" class="ack-pick" data-pick="${a.id}" data-keep="pick-${a.id}" aria-label="${t("alerts.pick", { text })}">` : ""}
           <input type="text" class="ack-note" data-note-for="${a.id}" data-keep="note-${a.id}" placeholder="${t("alerts.note")}"
             aria-label="${t("alerts.note_for", { text })}" maxlength="2000">
           <button type="button" class="secondary" data-ack="${a.id}"
             aria-label="${t("alerts.ack_one", { text })}">${t("alerts.ack")}</button></span>`
        : "";
      const extra = actions ? actions(a) : "";
      return html`<li data-alert-id="${a.id}" data-status="${a.status}" data-rule="${a.rule}" data-severity="${a.severity}">
        ${severityChipHtml(a.severity)}${silencedHtml(a, silences)}
        <span class="summary">${linkAxis ? axisLinkHtml(a) : withAxis ? html`<b>${a.axis}</b> · ` : ""}${text}
          <span class="span">${ruleName(a.rule)}${escalatedText(a)} · ${stateText(a)}</span>
          ${a.ack_note ? html`<span class="span note">“${a.ack_note}”</span>` : ""}</span>${ack}${extra}</li>`;
    })}`);
  const acknowledge = async (ids, button, note) => {
    if (!(await ensureKey(t("alerts.ack_needs_key")))) return;
    button.disabled = true;
    try {
      if (ids.length === 1) {
        await api(`/api/v1/alerts/${ids[0]}/ack`, { method: "POST", body: note ? { note } : {} });
      } else {
        await api("/api/v1/alerts/ack", { method: "POST", body: note ? { ids, note } : { ids } });
      }
      notify(t("alerts.acked", { n: ids.length }));
      onChange?.();
    } catch (error) {
      button.disabled = false;
      insertHtml(button, "afterend", html`<span class="form-msg error" role="alert">${describeError(error)}</span>`);
    }
  };
  for (const button of list.querySelectorAll("button[data-ack]")) {
    button.addEventListener("click", () => {
      const note = list.querySelector(`input[data-note-for="${button.dataset.ack}"]`)?.value.trim();
      acknowledge([Number(button.dataset.ack)], button, note);
    });
  }
  list.querySelector(".ack-all")?.addEventListener("change", (e) => {
    for (const box of list.querySelectorAll(".ack-pick")) box.checked = e.target.checked;
  });
  const selected = list.querySelector("button[data-ack-selected]");
  selected?.addEventListener("click", () => {
    const ids = [...list.querySelectorAll(".ack-pick:checked")].map((b) => Number(b.dataset.pick));
    if (ids.length) acknowledge(ids, selected, list.querySelector(".bulk-note")?.value.trim());
  });
}
