// Maintenance jobs on the head and axis pages: make one from an alert (one click), plan one,
// list the open ones, reschedule, cancel, and complete one with the adjustment made.
import { api, describeError, enc, features, shared } from "./api.js";
import { angleUnit, fmtDate, fmtMm, html, insertHtml, setHtml, setHtmlKeepingInput } from "./format.js";
import { t } from "./i18n.js";
import { ensureKey, notify } from "./shell.js";

let available = false;
const openJobByAlert = new Map(); // alert id -> the open job answering it (from the last list)
/** Whether this server has the jobs API (asked once, like the alerts API). */
export async function jobsAvailable() {
  available = Boolean((await features()).jobs);
  return available;
}

export async function loadJobs(query) {
  return api(shared.jobsPath(query));
}

/** The date a job made from an alert is planned for: the axis's P50 if still ahead, else tomorrow. */
export function plannedFromAlert(alert, axis) {
  const tomorrow = Date.now() + 86_400_000;
  const p50 = (alert.details && alert.details.due_p50) || (axis && axis.due_p50);
  const ms = p50 ? Math.max(Date.parse(p50), tomorrow) : tomorrow;
  return new Date(ms).toISOString();
}

/** The "make a job" button for an open alert (``html``); empty without the jobs API. */
export function jobActions(alert) {
  if (!available || alert.status === "resolved") return "";
  const job = openJobByAlert.get(alert.id);
  if (job) return html`<span class="span" data-job-for="${alert.id}">${t("jobs.answered_by", { when: fmtDate(job.planned_for) })}</span>`;
  return html`<button type="button" class="secondary" data-make-job="${alert.id}" data-axis="${alert.axis}"
    aria-label="${t("jobs.make_for", { rule: t(`rule.${alert.rule}`) })}">${t("jobs.make")}</button>`;
}

/** One click on "make a job" in ``list``: POST the job for the alert's axis, then ``onChange``. */
export function bindMakeJob(list, { serial, alertById, axisByName, onChange }) {
  list.addEventListener("click", async (event) => {
    const button = event.target.closest("button[data-make-job]");
    if (!button) return;
    if (!(await ensureKey(t("jobs.needs_key")))) return;
    const alert = alertById(Number(button.dataset.makeJob));
    const axisName = button.dataset.axis;
    button.disabled = true;
    try {
      const job = await api(`/api/v1/heads/${enc(serial)}/axes/${enc(axisName)}/jobs`, {
        method: "POST",
        body: { planned_for: plannedFromAlert(alert || {}, axisByName(axisName)), alert_id: Number(button.dataset.makeJob) },
      });
      button.replaceWith(Object.assign(document.createElement("span"), {
        className: "form-msg success", textContent: t("jobs.made", { when: fmtDate(job.planned_for) }),
      }));
      onChange?.();
    } catch (error) {
      button.disabled = false;
      insertHtml(button, "afterend", html`<span class="form-msg error" role="alert">${describeError(error)}</span>`);
    }
  });
}

function localDate(iso) {
  const d = new Date(iso);
  const pad = (n) => String(n).padStart(2, "0");
  return `${d.getFullYear()}-${pad(d.getMonth() + 1)}-${pad(d.getDate())}`;
}

function localNow() {
  const d = new Date();
  const pad = (n) => String(n).padStart(2, "0");
  return `${localDate(d.toISOString())}T${pad(d.getHours())}:${pad(d.getMinutes())}`;
}

function recommendationText(rec) {
  if (!rec || rec.shim_new_mm === undefined) return "";
  return t("jobs.rec", { now: fmtMm(rec.shim_now_mm), next: fmtMm(rec.shim_new_mm) });
}

function shimChange(rec) {
  if (!rec) return null;
  if (Number.isFinite(rec.shim_change_mm)) return rec.shim_change_mm;
  return Number.isFinite(rec.shim_new_mm) && Number.isFinite(rec.shim_now_mm) ? rec.shim_new_mm - rec.shim_now_mm : null;
}

/**
 * Draw the open jobs into ``container`` (a panel body) with reschedule / cancel / complete.
 * ``unitFor(axisName)`` gives the display unit for the complete form's backlash fields.
 */
/** An open job whose planned time has gone by: the server's mark (``planned_in_past``). */
export function plannedInPast(job) {
  return Boolean(job.planned_in_past);
}

/** What became of a finished job: done on … (with its adjustment) or cancelled on …. */
function finishedHtml(j) {
  if (j.status === "done") {
    return html`<span class="chip ok">${t("jobs.status.done")}</span> <span class="span">${t("jobs.done_on", { when: fmtDate(j.completed_at) })}</span>`;
  }
  return html`<span class="chip unknown">${t("jobs.status.cancelled")}</span> <span class="span">${t("jobs.cancelled_on", { when: fmtDate(j.cancelled_at || j.updated_at) })}</span>`;
}

function jobAxisHtml(j, withAxis, linkAxis) {
  if (linkAxis) {
    return html`<a class="axis-link" href="/heads/${enc(j.serial)}/axes/${enc(j.axis)}">${j.serial} ${j.axis}</a>${j.site ? html` <span class="span">${j.site}</span>` : ""} · `;
  }
  return withAxis ? `${t("head.axis", { axis: j.axis })} · ` : "";
}

/**
 * Draw ``items`` into ``container`` (a panel body): open jobs with reschedule / cancel /
 * complete, finished ones (done, cancelled) as history without actions. ``linkAxis`` starts
 * each job with a link to its axis (the fleet's job list); ``noneKey`` is said when empty;
 * ``history``: a list of finished jobs (it leaves the open jobs' alert links alone).
 * ``unitFor(axisName)`` gives the display unit for the complete form's backlash fields.
 */
export function renderJobs(container, items, { withAxis = false, linkAxis = false, unitFor, onChange, serial, noneKey = "jobs.none", history = false }) {
  if (!history) openJobByAlert.clear(); // the open jobs answer alerts; a history list leaves them
  for (const j of items) if (j.alert_id && j.status === "open") openJobByAlert.set(j.alert_id, j);
  const feed = serial
    ? html`<p class="sub"><a href="/api/v1/jobs.ics?serial=${enc(serial)}" data-testid="jobs-ics">${t("jobs.ics")}</a></p>` : "";
  if (!items.length) {
    setHtml(container, html`<p class="muted">${t(noneKey)}</p>${feed}`);
    return;
  }
  setHtmlKeepingInput(container, html`${feed}<ul class="jobs">${items.map((j) => html`
    <li data-job-id="${j.id}" data-status="${j.status}" data-late="${j.late ? "1" : "0"}" data-past="${plannedInPast(j) ? "1" : "0"}">
      <div class="job-head"><b>${jobAxisHtml(j, withAxis, linkAxis)}${t("jobs.planned_for", { when: fmtDate(j.planned_for) })}</b>
        ${j.late ? html`<span class="chip sev-critical" title="${t("jobs.late.title")}">${t("jobs.late")}</span>` : ""}
        ${plannedInPast(j) ? html`<span class="chip sev-major" data-testid="job-past">${t("jobs.past")}</span>` : ""}
        ${j.status === "open" ? "" : finishedHtml(j)}
        <span class="span">${[j.assignee, j.note].filter(Boolean).join(" · ")}</span></div>
      ${plannedInPast(j) ? html`<p class="span past-note">${t("jobs.past.explain")}</p>` : ""}
      <div class="span">${recommendationText(j.recommendation)}</div>
      ${j.status === "open" ? html`<div class="job-actions">
        <label class="nowrap">${t("jobs.move_to")} <input type="date" data-move="${j.id}" data-keep="move-${j.id}" value="${localDate(j.planned_for)}"></label>
        <button type="button" class="secondary" data-reschedule="${j.id}">${t("jobs.reschedule")}</button>
        <button type="button" class="secondary" data-cancel="${j.id}">${t("jobs.cancel")}</button>
        <button type="button" class="primary" data-complete="${j.id}">${t("jobs.complete")}</button>
      </div>
      <form class="stack hidden" data-complete-form="${j.id}" novalidate></form>
      <div class="form-msg" data-job-msg="${j.id}" role="status" aria-live="polite"></div>` : ""}
    </li>`)}</ul>`);
  const byId = new Map(items.map((j) => [String(j.id), j]));
  const msg = (id, text, kind) => {
    const el = container.querySelector(`[data-job-msg="${id}"]`);
    el.textContent = text;
    el.className = `form-msg ${kind}`;
  };
  /** Run ``fn`` (the write) with a key; say ``done(result)`` when it worked, the error if not
   *  (its fields named by the labels of the job's complete form). */
  const guarded = async (id, fn, done) => {
    if (!(await ensureKey(t("jobs.needs_key")))) return;
    try {
      const result = await fn();
      if (done) notify(done(result));
      onChange?.();
    } catch (error) {
      msg(id, describeError(error, container.querySelector(`[data-complete-form="${id}"]`)), "error");
    }
  };
  for (const b of container.querySelectorAll("[data-reschedule]")) {
    b.addEventListener("click", () => guarded(b.dataset.reschedule, async () => {
      const day = container.querySelector(`[data-move="${b.dataset.reschedule}"]`).value;
      if (!day) throw new Error(t("jobs.pick_date"));
      return api(`/api/v1/jobs/${b.dataset.reschedule}`, { method: "PATCH", body: { planned_for: new Date(`${day}T08:00`).toISOString() } });
    }, (job) => t("jobs.rescheduled", { when: fmtDate(job.planned_for) })));
  }
  for (const b of container.querySelectorAll("[data-cancel]")) {
    b.addEventListener("click", () => guarded(b.dataset.cancel, () =>
      api(`/api/v1/jobs/${b.dataset.cancel}`, { method: "PATCH", body: { status: "cancelled" } }),
    () => t("jobs.cancelled")));
  }
  for (const b of container.querySelectorAll("[data-complete]")) {
    b.addEventListener("click", () => {
      const job = byId.get(b.dataset.complete);
      const form = container.querySelector(`[data-complete-form="${job.id}"]`);
      const U = unitFor ? unitFor(job.axis) : angleUnit(null);
      const change = shimChange(job.recommendation);
      const before = job.recommendation ? U.value(job.recommendation.backlash_deg) : null;
      setHtml(form, html`
        <div class="field"><label for="jc-at-${job.id}">${t("adj.at")}</label>
          <input id="jc-at-${job.id}" name="at" data-field="performed_at" type="datetime-local" value="${localNow()}" required></div>
        <div class="field"><label for="jc-shim-${job.id}">${t("adj.shim")}</label>
          <input id="jc-shim-${job.id}" name="shim" data-field="shim_change_mm" type="number" step="0.001" value="${change === null ? "" : change.toFixed(3)}" required></div>
        <div class="field"><label for="jc-before-${job.id}">${t("adj.before", { unit: U.name })}</label>
          <input id="jc-before-${job.id}" name="before" data-field="backlash_before_deg" type="number" step="any" min="0" value="${before ?? ""}"></div>
        <div class="field"><label for="jc-after-${job.id}">${t("adj.after", { unit: U.name })}</label>
          <input id="jc-after-${job.id}" name="after" data-field="backlash_after_deg" type="number" step="any" min="0"></div>
        <div class="field"><label for="jc-tech-${job.id}">${t("adj.tech")}</label>
          <input id="jc-tech-${job.id}" name="tech" data-field="technician" type="text" maxlength="200" value="${job.assignee || ""}"></div>
        <div class="field full"><label for="jc-note-${job.id}">${t("adj.note")}</label>
          <textarea id="jc-note-${job.id}" name="note" rows="2" maxlength="4000"></textarea></div>
        <div class="full"><button type="submit" class="primary">${t("jobs.complete_submit")}</button></div>`);
      form.classList.remove("hidden");
      form.onsubmit = (event) => {
        event.preventDefault();
        guarded(job.id, async () => {
          const f = form.elements;
          const shim = Number(f.shim.value);
          if (f.shim.value.trim() === "" || !Number.isFinite(shim)) throw new Error(t("adj.bad_shim"));
          const body = { performed_at: new Date(f.at.value).toISOString(), shim_change_mm: shim };
          if (f.before.value.trim()) body.backlash_before_deg = U.fromUnit(Number(f.before.value));
          if (f.after.value.trim()) body.backlash_after_deg = U.fromUnit(Number(f.after.value));
          if (f.tech.value.trim()) body.technician = f.tech.value.trim();
          if (f.note.value.trim()) body.note = f.note.value.trim();
          return api(`/api/v1/jobs/${job.id}/complete`, { method: "POST", body });
        }, (done) => {
          const resolved = done.resolved_alerts?.length ?? 0;
          const shim = fmtMm(done.adjustment?.shim_change_mm ?? Number(form.elements.shim.value), { signed: true });
          return [t("jobs.completed", { shim }), resolved ? t("jobs.resolved_alerts", { n: resolved }) : ""].join(" ").trim();
        });
      };
      form.querySelector("input").focus();
    });
  }
}

/** The "plan a job" form of the axis page (POST …/jobs). */
export function bindPlanForm(form, { base, onChange }) {
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    const out = form.querySelector(".form-msg");
    if (!(await ensureKey(t("jobs.needs_key")))) return;
    const f = form.elements;
    if (!f.day.value) {
      out.className = "form-msg error";
      out.textContent = t("jobs.pick_date");
      return;
    }
    const body = { planned_for: new Date(`${f.day.value}T08:00`).toISOString() };
    if (f.assignee.value.trim()) body.assignee = f.assignee.value.trim();
    if (f.note.value.trim()) body.note = f.note.value.trim();
    try {
      const job = await api(`${base}/jobs`, { method: "POST", body });
      out.className = "form-msg success";
      out.textContent = t("jobs.made", { when: fmtDate(job.planned_for) });
      form.reset();
      onChange?.();
    } catch (error) {
      out.className = "form-msg error";
      out.textContent = describeError(error, form);
    }
  });
}
