// Fleet page: the heads' A and C axes a page at a time, filtered, sorted and counted by the
// server (GET /api/v1/heads, GET /api/v1/fleet/summary), and the next 12 months' due dates.
import { api, describeError, features, shared } from "./api.js";
import {
  DAY_MS, STATUSES, STATUS_COLOR, angleUnit, backlashHtml, chipHtml, dueHtml, esc,
  fmtDate, fmtRelative, fmtShort, growthHtml, html, insertHtml, num, setHtml, staleChipHtml,
} from "./format.js";
import { bindDownloads, csvHref, downloadsHtml } from "./exports.js";
import { t } from "./i18n.js";
import { BASE_LAYOUT, PLOT_CONFIG, layout, plotlyReady } from "./plot.js";
import { initShell, markReady, onAlertEvent, showBanner } from "./shell.js";

const HORIZON_DAYS = 365;
const MAX_LIMIT = 5000; // the list's largest page
const ROWS_STEP = shared.fleetRows; // heads a page: the table holds what the viewer asked for

const state = {
  heads: [], total: 0, summary: null, jobs: [], q: "", site: "", status: "", stale: false,
  sort: "due", alertsOnly: false,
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

/** The list's path for the filters and order on screen (the server filters and sorts). */
function listPath(offset, limit) {
  const query = { sort: state.sort };
  if (state.site) query.site = state.site;
  if (state.status) query.status = state.status;
  if (state.stale) query.stale = "true";
  if (state.alertsOnly) query.alerts = "true";
  if (state.q.trim()) query.q = state.q.trim();
  Object.assign(query, { limit, offset });
  return shared.fleetListPath(query);
}

/** CSV of the heads the filters select, in the order on screen. */
function renderDownloads() {
  const el = document.getElementById("fleet-downloads");
  if (!state.available?.csv) return;
  const links = [{ kind: "csv", label: t("exports.csv_heads"), href: csvHref(listPath(0, MAX_LIMIT)) }];
  if (state.available.jobs) links.push({ kind: "csv", label: t("exports.csv_jobs"), href: csvHref("/api/v1/jobs?status=open&limit=1000") });
  setHtml(el, html`${t("exports.label")} ${downloadsHtml(links)}`);
}

/** When an axis needs its adjustment: now if overdue, else its P50; unknown last. */
function axisDueMs(axis, now) {
  if (axis.status === "overdue") return now;
  return axis.due_p50 ? Date.parse(axis.due_p50) : Infinity;
}

let query = 0; // the newest list request: an older answer arriving late is dropped

/** Heads ``offset`` … ``offset + count`` of the list (in pages of at most MAX_LIMIT), or null
 *  when a newer request superseded this one. */
async function fetchHeads(offset, count) {
  const mine = ++query;
  const body = document.getElementById("fleet-body");
  body.dataset.loading = "1";
  const heads = [];
  let total = 0;
  try {
    for (let at = offset; at < offset + count; at += MAX_LIMIT) {
      const page = await api(listPath(at, Math.min(MAX_LIMIT, offset + count - at)));
      heads.push(...page.items);
      total = page.total;
      if (offset + heads.length >= total || page.items.length === 0) break;
    }
  } finally {
    if (mine === query) delete body.dataset.loading;
  }
  return mine === query ? { heads, total } : null;
}

/** The first rows for the filters (or as many as are shown, ``keepShown``), then the table. */
async function reloadTable({ keepShown = false } = {}) {
  writeUrl();
  const count = keepShown ? Math.max(state.heads.length, ROWS_STEP) : ROWS_STEP;
  const got = await fetchHeads(0, count);
  if (!got) return;
  state.heads = got.heads;
  state.total = got.total;
  renderTable();
}

async function showMore(count) {
  const got = await fetchHeads(state.heads.length, count);
  if (!got) return;
  state.heads = state.heads.concat(got.heads);
  state.total = got.total;
  renderTable();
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

const FIRST_SCREEN = 25; // heads (50 rows): more than a screen at 1366×900 and at 768×1024
let drawn = 0; // the newest table drawn: rows held back for it are dropped once it is redrawn

/** The table from ``state.heads``. With ``firstScreen``, only the first FIRST_SCREEN heads now
 *  (laying out 400 rows is most of the time before the first paint), and a function that
 *  appends the rest, called after that paint (a no-op when the table was redrawn meanwhile). */
function renderTable({ firstScreen = false } = {}) {
  const mine = ++drawn;
  const heads = state.heads;
  const shown = firstScreen ? heads.slice(0, FIRST_SCREEN) : heads;
  const body = document.getElementById("fleet-body");
  setHtml(body, html`${shown.map(headRows)}`);
  const rest = () => {
    if (mine === drawn && shown.length < heads.length) {
      insertHtml(body, "beforeend", html`${heads.slice(shown.length).map(headRows)}`);
    }
  };
  const more = document.getElementById("more");
  more.classList.toggle("hidden", heads.length >= state.total);
  more.querySelector("span").textContent = t("fleet.showing", { shown: heads.length, n: state.total });
  document.getElementById("empty").classList.toggle("hidden", state.total > 0);
  const n = state.summary ? state.summary.heads : state.total;
  document.getElementById("counts").textContent = t("fleet.counts", { shown: state.total, n });
  const u = angleUnit(1);
  for (const el of document.querySelectorAll(".unit-label")) el.textContent = `(${u.label.trim()})`;
  return rest;
}

/** Heads per status over the fleet (the server's counts); a chip filters the table by it. */
function renderTotals() {
  const el = document.getElementById("fleet-totals");
  const by = state.summary.by_status;
  setHtml(el, html`<span class="label">${t("fleet.totals")}</span> ${STATUSES.filter((s) => by[s]).map(
    (s) => html`<button type="button" class="total${state.status === s ? " on" : ""}" data-status="${s}" aria-pressed="${state.status === s}">${chipHtml(s)} <span class="n">${num(by[s], 0)}</span></button>`,
  )}`);
}

function renderSites() {
  const select = document.getElementById("f-site");
  const sites = state.summary.sites;
  setHtml(select, html`<option value="">${t("fleet.all_sites")}</option>${
    sites.map((s) => html`<option value="${s}">${s}</option>`)}`);
  select.value = sites.includes(state.site) ? state.site : "";
}

/** Axes for the due-date chart: the server's soonest due (P50) or overdue within 12 months. */
function chartRows(due, now) {
  const jobsByAxis = new Map();
  // The soonest open job of each axis.
  for (const job of [...state.jobs].sort((a, b) => Date.parse(a.planned_for) - Date.parse(b.planned_for))) {
    const key = `${job.serial} ${job.axis}`;
    if (!jobsByAxis.has(key)) jobsByAxis.set(key, job);
  }
  const rows = due.axes.map((axis) => {
    const key = `${axis.serial} ${axis.name}`;
    return { key, serial: axis.serial, axis, due: axisDueMs(axis, now), job: jobsByAxis.get(key) || null };
  });
  return { rows, more: due.more, later: due.later, unknown: due.unknown };
}

let measure;
/** Pixels the widest of ``labels`` takes as a y tick label (the charts' font), plus padding. */
function labelMarginPx(labels) {
  measure ??= document.createElement("canvas").getContext("2d");
  const font = BASE_LAYOUT.font;
  measure.font = `${font.size}px ${font.family}`;
  const widest = Math.max(0, ...labels.map((text) => measure.measureText(text).width));
  return Math.ceil(widest) + 14;
}

/** The width of the scroll box's scroll bar beside ``chart`` (0 when the rows fit): the
 *  dates above the box end where the rows' plot ends. */
function scrollbarPx(chart) {
  const box = chart.closest(".chart-scroll");
  return box ? box.offsetWidth - box.clientWidth : 0;
}

/** The chart's height for ``n`` rows: set before plotly.js is there, so the table below does
 *  not move when the chart is drawn. */
function timelineHeight(n) {
  return `${Math.max(120, 16 + 22 * n)}px`;
}

async function renderTimeline() {
  const Plotly = await plotlyReady();
  const now = Date.now();
  const end = now + HORIZON_DAYS * DAY_MS;
  const { rows, more, later, unknown } = chartRows(state.summary.due, now);
  const el = document.getElementById("timeline");
  el.style.height = timelineHeight(rows.length);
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
  // A tall chart scrolls in its box (.chart-scroll), its first rows the soonest. The legend and
  // the dates are a plot of their own above the box (#timeline-axis), on the same x range and
  // left margin, so they stay in view; the rows' plot repeats the date grid without labels.
  const xRange = [new Date(now - 3 * DAY_MS).toISOString(), new Date(end).toISOString()];
  // The left margin fits the widest row label, measured here once: Plotly's automargin would
  // measure every label and lay the chart out twice (bench/dashboard_compare.py).
  const left = labelMarginPx(y);
  const nowLine = { type: "line", xref: "x", yref: "paper", x0: new Date(now).toISOString(), x1: new Date(now).toISOString(), y0: 0, y1: 1, line: { color: "#b3261e", width: 1 } };
  await Plotly.react(el, traces, layout({
    margin: { l: left, r: 16, t: 4, b: 8 },
    xaxis: { type: "date", range: xRange, showticklabels: false },
    // Every row labelled (dtick 1): Plotly would otherwise thin the category labels.
    yaxis: { type: "category", autorange: "reversed", automargin: false, gridcolor: "#f0f2f5", tickmode: "linear", dtick: 1 },
    showlegend: false,
    shapes: [nowLine],
  }), { ...PLOT_CONFIG, displayModeBar: false });
  // The legend's entries: the rows' traces with one point each far outside the date range.
  const first = (v) => (Array.isArray(v) ? v[0] : v);
  const ghost = traces.map(({ type, mode, name, line, marker }) => ({
    type, mode, name, x: ["1971-01-01"], y: [0], hoverinfo: "skip",
    ...(line ? { line } : {}),
    ...(marker ? { marker: { ...marker, color: first(marker.color), symbol: first(marker.symbol) } } : {}),
  }));
  await Plotly.react("timeline-axis", rows.length ? ghost : [], layout({
    // 64 px: the legend at the top of the box, then the dates, over an 8 px plot strip.
    height: 64,
    margin: { l: left, r: 16 + scrollbarPx(el), t: 56, b: 0 },
    xaxis: { type: "date", side: "top", range: xRange, fixedrange: true, ticks: "outside" },
    yaxis: { visible: false, range: [1, 2], fixedrange: true },
    legend: { orientation: "h", yref: "container", y: 1, yanchor: "top", x: 0 },
    showlegend: rows.length > 0,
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
  stale.addEventListener("change", () => { state.stale = stale.checked; reloadTable(); });
  q.value = state.q;
  status.value = state.status;
  sort.value = state.sort;
  alerts.checked = state.alertsOnly;
  let timer;
  q.addEventListener("input", () => {
    clearTimeout(timer);
    timer = setTimeout(() => { state.q = q.value; reloadTable(); }, 120);
  });
  site.addEventListener("change", () => { state.site = site.value; reloadTable(); });
  status.addEventListener("change", () => { state.status = status.value; renderTotals(); reloadTable(); });
  sort.addEventListener("change", () => { state.sort = sort.value; reloadTable(); });
  alerts.addEventListener("change", () => { state.alertsOnly = alerts.checked; reloadTable(); });
  document.getElementById("f-clear").addEventListener("click", () => {
    Object.assign(state, { q: "", site: "", status: "", sort: "due", alertsOnly: false, stale: false });
    q.value = ""; site.value = ""; status.value = ""; sort.value = "due"; alerts.checked = false;
    stale.checked = false;
    renderTotals();
    reloadTable();
  });
  document.getElementById("filters").addEventListener("submit", (e) => e.preventDefault());
  document.getElementById("more-next").addEventListener("click", () => showMore(ROWS_STEP));
  document.getElementById("more-all").addEventListener("click", () => showMore(state.total - state.heads.length));
  document.getElementById("fleet-totals").addEventListener("click", (event) => {
    const chip = event.target.closest("button[data-status]");
    if (!chip) return;
    state.status = state.status === chip.dataset.status ? "" : chip.dataset.status;
    status.value = state.status;
    renderTotals();
    reloadTable();
  });
}

async function loadSummary() {
  state.summary = await api(shared.fleetSummaryPath);
}

// Live: alert events re-read the rows on screen and the aggregates (a reading may move a head
// in the order, its status and the counts), at most every half second.
let liveTimer;
function onAlert({ alert }) {
  if (!alert || !alert.serial) return;
  clearTimeout(liveTimer);
  liveTimer = setTimeout(async () => {
    try {
      await Promise.all([loadSummary(), reloadTable({ keepShown: true })]);
    } catch {
      return; // the next event or a reload will tell
    }
    renderTotals();
    renderTable();
    renderTimeline();
  }, 500);
}

async function main() {
  readUrl();
  const first = fetchHeads(0, ROWS_STEP);
  const summary = loadSummary();
  const available = features();
  const jobsPromise = available.then((f) => (f.jobs ? api(shared.fleetJobsPath) : null))
    .catch(() => null);
  bindDownloads(document.getElementById("fleet-downloads"));
  document.title = `${t("fleet.title")} · Shimcast`;
  initShell({ crumbs: [] }); // the header's page links mark this page
  bindFilters();
  // The table waits for its rows, the counts and the features, not for the open jobs: they
  // are the chart's, whose plotly.js is fetched after the table is painted anyway.
  try {
    const got = await first;
    await summary;
    if (got) Object.assign(state, { heads: got.heads, total: got.total });
    state.available = await available;
  } catch (error) {
    showBanner(t("fleet.load_failed", { error: describeError(error) }));
    markReady();
    return;
  }
  renderSites();
  renderTotals();
  const restOfTable = renderTable({ firstScreen: true });
  writeUrl();
  // The table and the status counts are the page's content: once they are painted (the frame
  // after this one), the page is usable (tableReady) and only then is plotly.js fetched and
  // compiled for the chart (ready). Its place is kept meanwhile.
  const timeline = document.getElementById("timeline");
  timeline.style.height = timelineHeight(state.summary.due.axes.length);
  timeline.dataset.loading = t("fleet.chart.loading");
  await new Promise((painted) => requestAnimationFrame(() => setTimeout(painted, 0)));
  document.body.dataset.tableReadyMs = String(Math.round(performance.now()));
  // plotly.js is asked for now, so that it arrives while the rest of the first page's rows are
  // laid out; the table is complete from the frame after this one (tableCompleteMs,
  // bench/dashboard.py). A failed load is reported where the chart awaits it.
  plotlyReady().catch(() => {});
  restOfTable();
  document.body.dataset.tableReady = "1";
  requestAnimationFrame(() => setTimeout(() => {
    document.body.dataset.tableCompleteMs = String(Math.round(performance.now()));
  }, 0));
  try {
    state.jobs = (await jobsPromise)?.items || [];
    await renderTimeline();
  } catch (error) {
    showBanner(t("fleet.chart_failed", { error: describeError(error) }));
  }
  delete timeline.dataset.loading;
  window.addEventListener("shimcast:unit", () => renderTable());
  onAlertEvent(onAlert);
  markReady();
}

main();
