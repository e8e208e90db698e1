// Parse the backlash CSVs that interferometer and calibrator software export:
// a time column, a value column and optionally a temperature column, separated by ";" "," or tab.
// Text in, rows with per-row errors out (no DOM); messages from the catalog.
import { t as msg } from "./i18n.js";

const TIME_NAMES = /^(time|timestamp|date|datetime|date[ /_-]?time|measured[ _]?at|zeit|datum|zeitpunkt|zeitstempel|time[ _]?utc|utc)$/;
const VALUE_NAMES = /(backlash|value|reversal|lost[ _]?motion|umkehr|spiel|wert|messwert)/;
const TEMP_NAMES = /(temp|°c|t_c|t \[c\])/;
const MAX_BACKLASH_DEG = 1;
const DAY_MS = 86_400_000;

function splitLine(line, separator) {
  const cells = [];
  let cell = "";
  let quoted = false;
  for (let i = 0; i < line.length; i += 1) {
    const c = line[i];
    if (quoted) {
      if (c === '"' && line[i + 1] === '"') { cell += '"'; i += 1; }
      else if (c === '"') quoted = false;
      else cell += c;
    } else if (c === '"') quoted = true;
    else if (c === separator) { cells.push(cell.trim()); cell = ""; }
    else cell += c;
  }
  cells.push(cell.trim());
  return cells;
}

export function detectSeparator(line) {
  const counts = { ";": 0, ",": 0, "\t": 0 };
  for (const c of line) if (c in counts) counts[c] += 1;
  if (counts["\t"] > 0 && counts["\t"] >= counts[";"]) return "\t";
  if (counts[";"] > 0) return ";";
  return ",";
}

/** Degrees or arc-seconds from a header such as "backlash [arcsec]" or "Umkehrspanne (°)". */
export function unitFromHeader(name) {
  const n = name.toLowerCase();
  if (/arc[ -]?sec|arcsec|″|"|\bsec\b|\bas\b|winkelsek/.test(n)) return "arcsec";
  if (/deg|°|grad/.test(n)) return "deg";
  return null;
}

/** Epoch ms of an exported time, or null; times without a zone are the viewer's local time. */
export function parseTime(text) {
  const s = text.trim();
  let m = s.match(/^(\d{4})-(\d{2})-(\d{2})(?:[T ](\d{2}):(\d{2})(?::(\d{2})(?:[.,](\d{1,6}))?)?)?\s*(Z|[+-]\d{2}:?\d{2})?$/i);
  if (m) {
    const [, y, mo, d, hh = "0", mi = "0", ss = "0", frac = "0", zone] = m;
    const ms = Math.round(Number(`0.${frac}`) * 1000);
    if (zone) {
      const iso = `${y}-${mo}-${d}T${hh.padStart(2, "0")}:${mi}:${ss.padStart(2, "0")}.${String(ms).padStart(3, "0")}${zone.toUpperCase() === "Z" ? "Z" : zone.length === 5 ? `${zone.slice(0, 3)}:${zone.slice(3)}` : zone}`;
      const t = Date.parse(iso);
      return Number.isNaN(t) ? null : t;
    }
    return localMs(+y, +mo, +d, +hh, +mi, +ss, ms);
  }
  m = s.match(/^(\d{1,2})\.(\d{1,2})\.(\d{4})(?:[ T](\d{1,2}):(\d{2})(?::(\d{2}))?)?$/);
  if (m) {
    const [, d, mo, y, hh = "0", mi = "0", ss = "0"] = m;
    return localMs(+y, +mo, +d, +hh, +mi, +ss, 0);
  }
  if (/^\d{9,11}(\.\d+)?$/.test(s)) return Math.round(Number(s) * 1000);
  return null;
}

function localMs(y, mo, d, hh, mi, ss, ms) {
  const date = new Date(y, mo - 1, d, hh, mi, ss, ms);
  if (date.getFullYear() !== y || date.getMonth() !== mo - 1 || date.getDate() !== d) return null;
  if (hh > 23 || mi > 59 || ss > 59) return null;
  return date.getTime();
}

export function parseNumber(text, decimalComma) {
  let s = text.trim().replace(/\s/g, "");
  if (!s) return null;
  if (decimalComma) s = s.replace(",", ".");
  if (!/^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$/.test(s)) return NaN;
  return Number(s);
}

function findColumn(header, pattern, taken) {
  return header.findIndex((h, i) => !taken.includes(i) && pattern.test(h.toLowerCase()));
}

/**
 * Rows of a backlash CSV: {line, measured_at (ISO, UTC), backlash_deg, temperature_c, errors}.
 * ``unitChoice``: "deg", "arcsec" or "auto" (from the value column's header, else degrees).
 */
export function parseReadingsCsv(text, { unitChoice = "auto", nowMs = Date.now() } = {}) {
  const lines = text.replace(/^\uFEFF/, "").split(/\r?\n/);
  const content = lines
    .map((line, i) => ({ line: i + 1, text: line }))
    .filter((l) => l.text.trim() && !l.text.trim().startsWith("#"));
  if (!content.length) return { problems: [msg("csv.empty")], rows: [] };
  const separator = detectSeparator(content[0].text);
  const decimalComma = separator !== ",";
  const first = splitLine(content[0].text, separator);
  const hasHeader = parseTime(first[0] || "") === null && first.some((c) => Number.isNaN(parseNumber(c, decimalComma)) || c === "");
  let columns;
  const problems = [];
  let header = [];
  if (hasHeader) {
    header = first;
    const time = findColumn(header, TIME_NAMES, []);
    const timeCol = time >= 0 ? time : header.findIndex((h) => /time|date|zeit|datum/i.test(h));
    const value = findColumn(header, VALUE_NAMES, [timeCol]);
    const temperature = findColumn(header, TEMP_NAMES, [timeCol, value]);
    columns = { time: timeCol, value, temperature: temperature >= 0 ? temperature : null };
    if (columns.time < 0) problems.push(msg("csv.no_time", { columns: header.join(", ") }));
    if (columns.value < 0) problems.push(msg("csv.no_value", { columns: header.join(", ") }));
  } else {
    columns = { time: 0, value: 1, temperature: first.length > 2 ? 2 : null };
  }
  const headerUnit = hasHeader && columns.value >= 0 ? unitFromHeader(header[columns.value]) : null;
  const valueUnit = unitChoice === "auto" ? headerUnit || "deg" : unitChoice;
  const unitNote = unitChoice === "auto"
    ? headerUnit ? msg("csv.units_header", { unit: valueUnit }) : msg("csv.units_assumed")
    : msg("csv.units", { unit: valueUnit });
  const rows = [];
  if (!problems.length) {
    for (const { line, text: raw } of hasHeader ? content.slice(1) : content) {
      const cells = splitLine(raw, separator);
      const errors = [];
      const timeText = cells[columns.time] ?? "";
      const t = parseTime(timeText);
      if (t === null) errors.push({ field: "measured_at", msg: msg("csv.err.time", { text: timeText }) });
      else if (t - nowMs > DAY_MS) errors.push({ field: "measured_at", msg: msg("csv.err.future") });
      const value = parseNumber(cells[columns.value] ?? "", decimalComma);
      let backlashDeg = null;
      if (value === null) errors.push({ field: "backlash_deg", msg: msg("csv.err.no_value") });
      else if (Number.isNaN(value)) errors.push({ field: "backlash_deg", msg: msg("csv.err.nan", { text: cells[columns.value] }) });
      else {
        backlashDeg = valueUnit === "arcsec" ? value / 3600 : value;
        if (backlashDeg < 0) errors.push({ field: "backlash_deg", msg: msg("csv.err.negative") });
        else if (backlashDeg >= MAX_BACKLASH_DEG) errors.push({ field: "backlash_deg", msg: msg("csv.err.too_big", { value, unit: valueUnit }) });
      }
      let temperatureC = null;
      if (columns.temperature !== null) {
        const temp = parseNumber(cells[columns.temperature] ?? "", decimalComma);
        if (temp !== null && Number.isNaN(temp)) errors.push({ field: "temperature_c", msg: msg("csv.err.nan", { text: cells[columns.temperature] }) });
        else if (temp !== null && (temp < -40 || temp > 150)) errors.push({ field: "temperature_c", msg: msg("csv.err.temp") });
        else temperatureC = temp;
      }
      rows.push({
        line,
        cells,
        measured_at: t === null ? null : new Date(t).toISOString(),
        backlash_deg: backlashDeg,
        temperature_c: temperatureC,
        errors,
      });
    }
    if (!rows.length) problems.push(msg("csv.no_rows"));
  }
  return { problems, rows, separator, columns, header, valueUnit, unitNote, hasHeader };
}

/** Map a 422 ``detail`` of POST …/backlash back to the rows that were sent. */
export function serverRowErrors(detail, sentRows) {
  const byRow = new Map();
  const general = [];
  for (const item of Array.isArray(detail) ? detail : []) {
    const loc = item.loc || [];
    if (loc[0] === "body" && loc[1] === "measurements" && Number.isInteger(loc[2]) && sentRows[loc[2]]) {
      const row = sentRows[loc[2]];
      if (!byRow.has(row)) byRow.set(row, []);
      byRow.get(row).push({ field: loc[3] ?? "", msg: item.msg });
    } else {
      general.push(`${loc.slice(1).join(".")}: ${item.msg}`);
    }
  }
  if (!Array.isArray(detail) && detail) general.push(String(detail));
  return { byRow, general };
}
