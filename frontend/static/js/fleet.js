// Fleet page: every head's A and C axes, filters, sort, and the next 12 months' due dates.
import { api, describeError, features, shared } from "./api.js";
import {
  DAY_MS, STATUS_COLOR, STATUS_RANK, angleUnit, backlashHtml, chipHtml, dueHtml, esc,
  fmtDate, fmtRelative, fmtShort, growthHtml, html, num, setHtml, staleChipHtml,
} from "./format.js";
import { bindDownloads, csvHref, downloadsHtml } from "./exports.js";
import { t } from "./i18n.js";
import { PLOT_CONFIG, layout, plotlyReady } from "./plot.js";
import { initShell, markReady, onAlertEvent, showBanner } from "./shell.js";

const HORIZON_DAYS = 365;
const CHART_ROWS = 40;

const ROWS_STEP = 200;
const state = {
  heads: [], jobs: [], q: "", site: "", status: "", stale: false, sort: "due", alertsOnly: false,
  shown: ROWS_STEP,
};

function readUrl() {
  const p = new URLSearchParams(location.search);
  state.q = p.get("q") || "";
  state.site = p.get("site") || "";
  state.status = p.get("status") || "";
  state.sort = ["due", "backlash", "serial"].includes(p.get("sort")) ? p.get("sort") : "due";
  state.alertsOnly = p.get("alerts") === "1";
  state.stale = p.get("stale") === "1";
}

function writeUrl() {
  const p = new URLSearchParams();
  if (state.q) p.set("q", state.q);
  if (state.site) p.set("site", state.site);
  if (state.status) p.set("status", state.status);
  if (state.sort !== "due") p.set("sort", state.sort);
  if (state.alertsOnly) p.set("alerts", "1");
  if (state.stale) p.set("stale", "1");
  const query = p.toString();
  history.replaceState(null, "", query ? `?${query}` : location.pathname);
  renderDownloads();
}

/** CSV of the heads the filters select (server-side filters: site, status, stale, q). */
function renderDownloads() {
  const el = document.getElementById("fleet-downloads");
  if (!state.available?.csv) return;
  const p = new URLSearchParams({ limit: "5000" });
  if (state.site) p.set("site", state.site);
  if (state.status) p.set("status", state.status);
  if (state.stale) p.set("stale", "true");
  if (state.q.trim()) p.set("q", state.q.trim());
  const links = [{ kind: "csv", label: t("exports.csv_heads"), href: csvHref(`/api/v1/heads?${p}`) }];
  if (state.available.jobs) links.push({ kind: "csv", label: t("exports.csv_jobs"), href: csvHref("/api/v1/jobs?status=open&limit=1000") });
  setHtml(el, html`${t("exports.label")} ${downloadsHtml(links)}`);
}

async function loadHeads() {
  const heads = [];
  for (let offset = 0; ; offset += shared.headsPageSize) {
    const page = await api(shared.headsPath(offset));
    heads.push(...page.items);
    if (heads.length >= page.total || page.items.length === 0) break;
  }
  return heads;
}

/** When an axis needs its adjustment: now if overdue, else its P50; unknown last. */
function axisDueMs(axis, now) {
  if (axis.status === "overdue") return now;
  return axis.due_p50 ? Date.parse(axis.due_p50) : Infinity;
}

function headDueMs(head, now) {
  return Math.min(...head.axes.map((a) => axisDueMs(a, now)), Infinity);
}

function headLoad(head) {
  let worst = -Infinity;
  for (const a of head.axes) {
    if (a.backlash_deg !== null && a.limit_deg) worst = Math.max(worst, a.backlash_deg / a.limit_deg);
  }
  return worst;
}

function visibleHeads() {
  const now = Date.now();
  const q = state.q.trim().toLowerCase();
  const heads = state.heads.filter(
    (h) =>
      (!q || h.serial.toLowerCase().includes(q) || h.name.toLowerCase().includes(q) ||
        h.machine.toLowerCase().includes(q)) &&
      (!state.site || h.site === state.site) &&
      (!state.status || h.status === state.status) &&
      (!state.alertsOnly || h.axes.some((a) => a.open_alerts > 0)) &&
      (!state.stale || h.stale),
  );
  const bySerial = (a, b) => (a.serial < b.serial ? -1 : a.serial > b.serial ? 1 : 0);
  if (state.sort === "serial") heads.sort(bySerial);
  else if (state.sort === "backlash") heads.sort((a, b) => headLoad(b) - headLoad(a) || bySerial(a, b));
  else {
    const key = new Map(heads.map((h) => [h, headDueMs(h, now)]));
    heads.sort((a, b) => key.get(a) - key.get(b) || STATUS_RANK[b.status] - STATUS_RANK[a.status] || bySerial(a, b));
  }
  return heads;
}

function axisCells(axis, serial) {
  const U = angleUnit(axis.wheel_pitch_radius_mm);
  const share = axis.backlash_deg !== null && axis.limit_deg ? axis.backlash_deg / axis.limit_deg : null;
  const shareText = share === null ? "" : html`<div class="span">${t("fleet.share", { pct: num(share * 100, 0) })}</div>`;
  const alerts = axis.open_alerts || 0;
  const axisHref = `/heads/${encodeURIComponent(serial)}/axes/${encodeURIComponent(axis.name)}`;
  return html`<td><a href="${axisHref}" aria-label="${t("fleet.axis_link", { serial, axis: axis.name })}">${axis.name}</a></td>
    <td><div class="chips">${chipHtml(axis.status)}${axis.stale ? staleChipHtml(axis.last_measured_at) : ""}</div></td>
    <td class="num">${backlashHtml(axis, U)}${shareText}</td>
    <td class="num">${growthHtml(axis, U)}</td>
    <td>${dueHtml(axis)}</td>
    <td class="num"><span class="alerts-n${alerts ? "" : " zero"}" data-alerts="${alerts}">${alerts}</span></td>
    <td class="nowrap">${axis.last_measured_at ? html`${fmtShort(axis.last_measured_at)} <span class="span">${fmtRelative(axis.last_measured_at)}</span>` : html`<span class="muted">${t("fleet.never")}</span>`}</td>`;
}

function headRows(head) {
  const href = `/heads/${encodeURIComponent(head.serial)}`;
  const n = Math.max(head.axes.length, 1);
  const info = html`<td class="serial headinfo" rowspan="${n}"><a href="${href}">${head.serial}</a>
      <div class="span">${head.name}</div></td>
    <td class="headinfo wide-only" rowspan="${n}">${head.site}<div class="span">${head.machine}</div></td>`;
  if (!head.axes.length) return html`<tr class="head-first" data-serial="${head.serial}">${info}<td colspan="7" class="muted">${t("fleet.no_axes")}</td></tr>`;
  return head.axes.map((axis, i) => {
    const cells = axisCells(axis, head.serial);
    return html`<tr class="${i === 0 ? "head-first" : ""}" data-serial="${head.serial}" data-axis="${axis.name}" data-status="${axis.status}" data-stale="${axis.stale ? "1" : "0"}">${i === 0 ? info : ""}${cells}</tr>`;
  });
}

function renderTable({ keepShown = false } = {}) {
  if (!keepShown) state.shown = ROWS_STEP;
  const heads = visibleHeads();
  // A few hundred heads at a time: the first rows are the ones due soonest, and a table of
  // thousands of rows costs seconds of layout.
  const shown = heads.slice(0, state.shown);
  setHtml(document.getElementById("fleet-body"), html`${shown.map(headRows)}`);
  const more = document.getElementById("more");
  more.classList.toggle("hidden", shown.length >= heads.length);
  more.querySelector("span").textContent = t("fleet.showing", { shown: shown.length, n: heads.length });
  document.getElementById("empty").classList.toggle("hidden", heads.length > 0);
  document.getElementById("counts").textContent = t("fleet.counts", { shown: heads.length, n: state.heads.length });
  const u = angleUnit(1);
  for (const el of document.querySelectorAll(".unit-label")) el.textContent = `(${u.label.trim()})`;
  writeUrl();
}

function renderSites() {
  const select = document.getElementById("f-site");
  const sites = [...new Set(state.heads.map((h) => h.site).filter(Boolean))].sort();
  setHtml(select, html`<option value="">${t("fleet.all_sites")}</option>${
    sites.map((s) => html`<option value="${s}">${s}</option>`)}`);
  select.value = sites.includes(state.site) ? state.site : "";
}

/** Axes for the due-date chart: due (P50) or overdue within the next 12 months, soonest first. */
function chartRows(heads, now) {
  const end = now + HORIZON_DAYS * DAY_MS;
  const jobsByAxis = new Map();
  // The soonest open job of each axis.
  for (const job of [...state.jobs].sort((a, b) => Date.parse(a.planned_for) - Date.parse(b.planned_for))) {
    const key = `${job.serial} ${job.axis}`;
    if (!jobsByAxis.has(key)) jobsByAxis.set(key, job);
  }
  const rows = [];
  let later = 0;
  let unknown = 0;
  for (const head of heads) {
    for (const axis of head.axes) {
      const key = `${head.serial} ${axis.name}`;
      const due = axisDueMs(axis, now);
      if (!Number.isFinite(due)) {
        unknown += 1;
        continue;
      }
      if (due > end) {
        later += 1;
        continue;
      }
      rows.push({ key, serial: head.serial, axis, due, job: jobsByAxis.get(key) || null });
    }
  }
  rows.sort((a, b) => a.due - b.due || (a.key < b.key ? -1 : 1));
  return { rows: rows.slice(0, CHART_ROWS), more: Math.max(rows.length - CHART_ROWS, 0), later, unknown };
}

async function renderTimeline() {
  const Plotly = await plotlyReady();
  const now = Date.now();
  const end = now + HORIZON_DAYS * DAY_MS;
  const { rows, more, later, unknown } = chartRows(state.heads, now);
  const el = document.getElementById("timeline");
  el.style.height = `${Math.max(160, 70 + 22 * rows.length)}px`;
  const clip = (ms) => new Date(Math.min(Math.max(ms, now), end)).toISOString();
  // y: one category per axis, soonest at the top.
  const y = rows.map((r) => r.key);
  const bandX = [];
  const bandY = [];
  for (const r of rows) {
    const a = r.axis;
    const lo = a.status === "overdue" ? now : a.due_p10 ? Date.parse(a.due_p10) : r.due;
    const hi = a.due_p90 ? Date.parse(a.due_p90) : end;
    bandX.push(clip(lo), clip(hi), null);
    bandY.push(r.key, r.key, null);
  }
  const hover = rows.map((r) => {
    const a = r.axis;
    const p = a.status === "overdue" ? t("due.now") : fmtDate(a.due_p50);
    const band = a.due_p10 ? `${fmtDate(a.due_p10)} – ${a.due_p90 ? fmtDate(a.due_p90) : t("why.no_band")}` : "";
    return `${esc(r.key)} · ${esc(t(`status.${a.status}`))}<br>P50 ${esc(p)}${band ? `<br>P10–P90 ${esc(band)}` : ""}`;
  });
  const traces = [
    { type: "scatter", mode: "lines", x: bandX, y: bandY, name: t("fleet.chart.band"),
      line: { color: "rgba(31,95,139,0.35)", width: 9 }, hoverinfo: "skip", connectgaps: false },
    { type: "scatter", mode: "markers", x: rows.map((r) => new Date(r.due).toISOString()), y,
      name: t("fleet.chart.p50"), customdata: hover, hovertemplate: "%{customdata}<extra></extra>",
      marker: { symbol: "line-ns-open", size: 16, line: { width: 3 },
        color: rows.map((r) => STATUS_COLOR[r.axis.status] || STATUS_COLOR.unknown) } },
  ];
  const withJob = rows.filter((r) => r.job);
  if (withJob.length) {
    // The server flags an open job planned after the axis's P90 (`late`).
    const late = (r) => Boolean(r.job.late);
    traces.push({ type: "scatter", mode: "markers", name: t("fleet.chart.job"),
      x: withJob.map((r) => clip(Date.parse(r.job.planned_for))), y: withJob.map((r) => r.key),
      customdata: withJob.map((r) => `${esc(r.key)}: ${esc(t("jobs.planned_for", { when: fmtDate(r.job.planned_for) }))}${late(r) ? `<br><b>${esc(t("fleet.chart.job_late"))}</b>` : ""}`),
      hovertemplate: "%{customdata}<extra></extra>", meta: withJob.map((r) => (late(r) ? "late" : "ok")),
      marker: { symbol: withJob.map((r) => (late(r) ? "x" : "diamond")), size: 11,
        color: withJob.map((r) => (late(r) ? "#b3261e" : "#2e7d4f")), line: { width: 1, color: "#1d2733" } } });
  }
  await Plotly.react(el, traces, layout({
    margin: { l: 10, r: 16, t: 8, b: 40 },
    xaxis: { type: "date", range: [new Date(now - 3 * DAY_MS).toISOString(), new Date(end).toISOString()] },
    yaxis: { type: "category", autorange: "reversed", automargin: true, gridcolor: "#f0f2f5" },
    legend: { orientation: "h", y: 1.02, yanchor: "bottom", x: 0 },
    showlegend: rows.length > 0,
    shapes: [{ type: "line", xref: "x", yref: "paper", x0: new Date(now).toISOString(), x1: new Date(now).toISOString(), y0: 0, y1: 1, line: { color: "#b3261e", width: 1 } }],
  }), { ...PLOT_CONFIG, displayModeBar: false });
  el.removeAllListeners?.("plotly_click");
  el.on("plotly_click", (event) => {
    const row = rows.find((r) => r.key === event.points[0].y);
    if (row) location.href = `/heads/${encodeURIComponent(row.serial)}/axes/${encodeURIComponent(row.axis.name)}`;
  });
  const bits = [t("fleet.chart.note")];
  if (!rows.length) bits.push(t("fleet.chart.empty"));
  if (more) bits.push(t("fleet.chart.more", { n: more }));
  bits.push(t("fleet.chart.later", { later, unknown }));
  document.getElementById("timeline-note").textContent = bits.join(" ");
}

function bindFilters() {
  const q = document.getElementById("f-q");
  const site = document.getElementById("f-site");
  const status = document.getElementById("f-status");
  const sort = document.getElementById("f-sort");
  const alerts = document.getElementById("f-alerts");
  const stale = document.getElementById("f-stale");
  stale.checked = state.stale;
  stale.addEventListener("change", () => { state.stale = stale.checked; renderTable(); });
  q.value = state.q;
  status.value = state.status;
  sort.value = state.sort;
  alerts.checked = state.alertsOnly;
  let timer;
  q.addEventListener("input", () => {
    clearTimeout(timer);
    timer = setTimeout(() => { state.q = q.value; renderTable(); }, 120);
  });
  site.addEventListener("change", () => { state.site = site.value; renderTable(); });
  status.addEventListener("change", () => { state.status = status.value; renderTable(); });
  sort.addEventListener("change", () => { state.sort = sort.value; renderTable(); });
  alerts.addEventListener("change", () => { state.alertsOnly = alerts.checked; renderTable(); });
  document.getElementById("f-clear").addEventListener("click", () => {
    Object.assign(state, { q: "", site: "", status: "", sort: "due", alertsOnly: false, stale: false });
    q.value = ""; site.value = ""; status.value = ""; sort.value = "due"; alerts.checked = false;
    stale.checked = false;
    renderTable();
  });
  document.getElementById("filters").addEventListener("submit", (e) => e.preventDefault());
  document.getElementById("more-next").addEventListener("click", () => {
    state.shown += ROWS_STEP;
    renderTable({ keepShown: true });
  });
  document.getElementById("more-all").addEventListener("click", () => {
    state.shown = Infinity;
    renderTable({ keepShown: true });
  });
}

// Live: an alert event re-reads that head (its counts and, after a reading, its status).
const pending = new Set();
let liveTimer;
function onAlert({ alert }) {
  if (!alert || !alert.serial) return;
  pending.add(alert.serial);
  clearTimeout(liveTimer);
  liveTimer = setTimeout(async () => {
    const serials = [...pending];
    pending.clear();
    for (const serial of serials) {
      try {
        const head = await api(`/api/v1/heads/${encodeURIComponent(serial)}`);
        const i = state.heads.findIndex((h) => h.serial === serial);
        if (i >= 0) state.heads[i] = head;
        else state.heads.push(head);
      } catch {
        // The head may have gone; the next full load will tell.
      }
    }
    renderTable({ keepShown: true });
    renderTimeline();
  }, 250);
}

async function main() {
  readUrl();
  const headsPromise = loadHeads();
  const available = features();
  const jobsPromise = available.then((f) => (f.jobs ? api("/api/v1/jobs?status=open&limit=1000") : null))
    .catch(() => null);
  bindDownloads(document.getElementById("fleet-downloads"));
  document.title = `${t("fleet.title")} · Shimcast`;
  initShell({ crumbs: [{ label: t("fleet.title") }] });
  bindFilters();
  try {
    state.heads = await headsPromise;
    state.jobs = (await jobsPromise)?.items || [];
    state.available = await available;
  } catch (error) {
    showBanner(t("fleet.load_failed", { error: describeError(error) }));
    markReady();
    return;
  }
  renderSites();
  renderTable();
  try {
    await renderTimeline();
  } catch (error) {
    showBanner(t("fleet.chart_failed", { error: describeError(error) }));
  }
  window.addEventListener("shimcast:unit", () => renderTable({ keepShown: true }));
  onAlertEvent(onAlert);
  markReady();
}

main();
