// Axis page: loads the page state (axis-page.js) and draws its panels from it — trend, friction,
// shim card, positioning, header, latest readings, the adjustment and CSV upload forms, each a
// module of its own (axis-*.js) — and the alerts and jobs lists (alerts.js, jobs.js).
import { api, describeError, enc, features, shared } from "./api.js";
import { refreshAlertList } from "./alerts.js";
import { mountSilences, silenceMap } from "./silences.js";
import { refreshSources } from "./sources.js";
import { DAY_MS, html, setHtml } from "./format.js";
import { bindDownloads, csvHref, downloadsHtml } from "./exports.js";
import { t } from "./i18n.js";
import { bindMakeJob, bindPlanForm, jobActions, jobsAvailable, loadJobs, renderJobs } from "./jobs.js";
import { afterPaint } from "./plot.js";
import { initShell, markReady, onAlertEvent, showBanner } from "./shell.js";
import { U, axisName, base, reads, serial, state } from "./axis-page.js";
import { loadCurrent, renderFriction } from "./axis-friction.js";
import { renderHeader } from "./axis-header.js";
import { loadCompareOptions, mountTrend, renderTrend } from "./axis-trend.js";
import { loadReadings, mountReadings, renderReadings } from "./axis-readings.js";
import { renderPositioning } from "./axis-positioning.js";
import { mountShim, renderShim } from "./axis-shim.js";
import { mountAdjustmentForm, mountUploadForm, renderUpload } from "./axis-forms.js";

// ---------- latest readings ----------

async function refreshReadings() {
  await loadReadings(state);
  renderReadings(state);
}

// ---------- alerts and jobs ----------

async function refreshAlerts(after) {
  await refreshAlertList(document.getElementById("alerts"), state.alertsAvailable,
    { serial, axis: axisName }, { after, onChange: refreshAfterWrite, unitFor: U, actions: jobActions,
      silences: state.silences, onItems: (items) => { state.alerts = items; } });
}

/** Jobs and alerts fetched in parallel; the alerts are drawn once the jobs are known. */
function refreshJobsThenAlerts() {
  const jobs = refreshJobs();
  return Promise.all([jobs, refreshAlerts(jobs)]);
}

async function refreshJobs() {
  document.getElementById("jobs-section").classList.toggle("hidden", !state.jobsAvailable);
  if (!state.jobsAvailable) return;
  const body = document.getElementById("jobs");
  try {
    const [page, done, cancelled] = await Promise.all(shared.axisJobQueries(serial, axisName).map(loadJobs));
    renderJobs(body, page.items, { unitFor: U, onChange: refreshAfterWrite, serial });
    // Finished jobs stay here as the axis's history, the latest first.
    const finished = [...done.items, ...cancelled.items]
      .sort((a, b) => Date.parse(b.completed_at || b.cancelled_at || b.updated_at) - Date.parse(a.completed_at || a.cancelled_at || a.updated_at));
    renderJobs(document.getElementById("jobs-history"), finished, { history: true, noneKey: "jobs.history.none" });
  } catch (error) {
    setHtml(body, html`<p class="muted">${describeError(error)}</p>`);
  }
}

async function refreshAfterWrite() {
  // Jobs first: an alert already answered by a job says so instead of offering "make a job".
  await Promise.all([refreshJobsThenAlerts(), reloadEstimates()]);
}

// ---------- loading ----------

/** The panels drawn from the page state: each a render function of it (axis-*.js). */
const PANELS = [
  renderHeader, renderShim, renderTrend, renderFriction, renderPositioning, renderReadings, renderUpload,
];

/** Every panel from the page state as it is now (after a unit change: nothing is fetched). */
function renderPanels() {
  return Promise.all(PANELS.map((render) => render(state)));
}

/** The friction panel after a (re)load of the history: the raw current only where needed. */
async function drawFriction() {
  await loadCurrent(state);
  await renderFriction(state);
}

async function reloadEstimates() {
  const [axis, history, shim] = await Promise.all([
    api(reads.axis), api(reads.history), api(reads.shim).catch(() => null),
  ]);
  Object.assign(state, { axis, history, shim });
  renderHeader(state);
  renderShim(state);
  await Promise.all([renderTrend(state), drawFriction()]);
}

function renderDownloads(available) {
  const links = [];
  if (available.reports) {
    links.push({ kind: "pdf", label: t("exports.report_axis"), href: `${base}/report.pdf` });
    links.push({ kind: "pdf", label: t("exports.report_head"), href: `/api/v1/heads/${enc(serial)}/report.pdf` });
  }
  if (available.csv) {
    links.push({ kind: "csv", label: t("exports.csv_readings"), href: csvHref(`${base}/backlash?limit=10000`) });
    links.push({ kind: "csv", label: t("exports.csv_adjustments", { axis: axisName }), href: csvHref(`${base}/adjustments?limit=1000`) });
    if (available.alerts) links.push({ kind: "csv", label: t("exports.csv_alerts"), href: csvHref(`/api/v1/alerts?serial=${enc(serial)}&axis=${enc(axisName)}&limit=1000`) });
  }
  setHtml(document.getElementById("axis-downloads"), links.length ? html`${t("exports.label")} ${downloadsHtml(links)}` : html``);
}

/** No such axis (or it failed to load): say so, and leave no panel on "Loading…". */
function showNotFound(message) {
  showBanner(message);
  document.getElementById("axis-title").textContent = t("axis.not_found_title");
  for (const section of document.querySelectorAll("main section, main .grid2, main .grid-axis")) section.classList.add("hidden");
  setHtml(document.getElementById("axis-sub"),
    html`<a href="/heads/${enc(serial)}">${serial}</a> · <a href="/">${t("head.back_to_fleet")}</a>`);
}

/** This axis's silences (its own and its head's): made, listed, ended; alerts redrawn after. */
function mountSilencePanel(available) {
  const section = document.getElementById("silences-section");
  section.classList.toggle("hidden", !available.silences);
  if (!available.silences) return;
  let loaded = false;
  mountSilences(document.getElementById("silences"), {
    serial,
    axes: [axisName],
    fixedAxis: axisName,
    onChange: (items) => {
      state.silences = silenceMap(items);
      if (loaded) refreshAlerts();
      loaded = true;
    },
  })();
}

async function main() {
  document.title = `${serial} ${axisName} · Shimcast`;
  const loads = Promise.all([
    api(reads.axis), api(reads.history), api(reads.shim).catch(() => null),
    api(reads.positioning).catch(() => null),
  ]);
  loads.catch(() => {}); // awaited below; a 404 is handled there
  const shell = initShell({ crumbs: [{ label: t("fleet.title"), href: "/" },
    { label: serial, href: `/heads/${enc(serial)}` }, { label: t("head.axis", { axis: axisName }) }] });
  mountAdjustmentForm({ onChange: reloadEstimates });
  mountShim(state);
  mountUploadForm(state, { onChange: reloadEstimates });
  mountReadings(state, { onChange: refreshAfterWrite });
  mountTrend(state);
  bindDownloads(document.getElementById("axis-downloads"));
  bindPlanForm(document.getElementById("plan-form"), { base, onChange: refreshJobs });
  bindMakeJob(document.getElementById("alerts"), {
    serial,
    alertById: (id) => state.alerts.find((a) => a.id === id),
    axisByName: () => state.axis,
    onChange: refreshAfterWrite,
  });
  try {
    const [axis, history, shim, positioning] = await loads;
    Object.assign(state, { axis, history, shim, positioning });
    state.available = await features();
    state.alertsAvailable = Boolean(state.available.alerts);
    state.jobsAvailable = await jobsAvailable();
    // A job is planned for the P50 by default (tomorrow if that has passed).
    const day = new Date(Math.max(axis.due_p50 ? Date.parse(axis.due_p50) : 0, Date.now() + DAY_MS));
    document.getElementById("plan-day").value =
      `${day.getFullYear()}-${String(day.getMonth() + 1).padStart(2, "0")}-${String(day.getDate()).padStart(2, "0")}`;
    renderHeader(state);
    renderShim(state);
    renderDownloads(await features());
    loadCompareOptions(state); // not awaited: the comparison list is not part of the first view
    mountSilencePanel(await features()); // not awaited either
    await Promise.all([
      // The chart strikes out the void readings of the latest list when the history has no
      // ``void`` column: the list first.
      refreshReadings().then(() => renderTrend(state)), drawFriction(), renderPositioning(state), refreshJobsThenAlerts(),
      refreshSources(document.getElementById("sources-section"), serial, axisName),
    ]);
  } catch (error) {
    showNotFound(error.status === 404 ? t("axis.not_found", { serial, axis: axisName })
      : t("axis.load_failed", { error: describeError(error) }));
  }
  await shell;
  window.addEventListener("shimcast:unit", () => {
    if (!state.history) return;
    renderPanels();
    refreshAlerts(); // alerts and jobs are drawn by alerts.js and jobs.js, in the unit of U
    refreshJobs();
  });
  onAlertEvent(({ alert }) => {
    if (alert && alert.serial === serial && alert.axis === axisName) {
      refreshAlerts();
      reloadEstimates().catch(() => {});
    }
  });
  await afterPaint();
  markReady();
}

main();
