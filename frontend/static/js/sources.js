// The axis page's machine-connection panel: the sources that feed this axis (MTConnect agents,
// OPC UA servers), their state and counters, and the gaps they could not deliver.
import { api, describeError, shared } from "./api.js";
import { fmtDateTime, html, setHtml } from "./format.js";
import { t } from "./i18n.js";

function gapText(gap) {
  if (gap.kind === "out_of_range") {
    return t("sources.gap.out_of_range", {
      from: gap.from_sequence ?? "?",
      to: gap.to_sequence ?? "?",
      lost: gap.lost ?? "?",
    });
  }
  return t("sources.gap.restart");
}

/** One source: kind, address, state, counters, last error and its latest gaps; ``head`` (html)
 *  says which head it feeds and ``actions`` (html) its buttons (the fleet's sources page). */
export function sourceHtml(source, gaps, { head = "", actions = "" } = {}) {
  const s = source.status;
  const error = s.last_error ? html`<p class="muted">${t("sources.last_error")}: ${s.last_error}</p>` : "";
  const gapItems = gaps.items.map((g) =>
    html`<li><time datetime="${g.detected_at}">${fmtDateTime(g.detected_at)}</time> — ${gapText(g)}</li>`);
  return html`<article class="source" data-source="${source.id}">
    <p>${head ? html`${head} · ` : ""}<strong>${source.kind === "opcua" ? "OPC UA" : "MTConnect"}</strong> ${source.url}
      <span class="chip" data-state="${s.state}">${t(`sources.state.${s.state}`)}</span></p>
    <p>${t("sources.counts", { samples: s.samples, gaps: s.gaps, restarts: s.restarts })}
      ${s.last_seen_at ? ` · ${t("sources.last_seen")} ${fmtDateTime(s.last_seen_at)}` : ""}</p>
    ${error}
    ${gapItems.length ? html`<ul class="gaps">${gapItems}</ul>` : html`<p class="muted">${t("sources.no_gaps")}</p>`}
    ${actions}
  </article>`;
}

/** Show the panel when a source maps this axis; it stays hidden otherwise (or without access). */
export async function refreshSources(section, serial, axis) {
  const body = section.querySelector(".sources-body");
  try {
    const page = await api(shared.sourcesPath(serial));
    const mine = page.items.filter((source) => source.axes && source.axes[axis]);
    if (!mine.length) return;
    const gaps = await Promise.all(
      mine.map((source) => api(`/api/v1/sources/${source.id}/gaps?limit=5`)));
    setHtml(body, html`${mine.map((source, i) => sourceHtml(source, gaps[i]))}`);
    section.classList.remove("hidden");
  } catch (error) {
    if (error.status === 401 || error.status === 403) return; // a reader without the key
    body.textContent = describeError(error);
    section.classList.remove("hidden");
  }
}
