"""The dashboard in Chromium against a real server: fleet, head and axis pages, writes, SSE."""

import os
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path
from urllib.parse import quote

import pytest

from shimcast.core.drive import DRIVE
from shimcast.core.estimation import STATUS_RANK

pytestmark = pytest.mark.browser

# The committed screenshots are refreshed only on request, so `make test` leaves the tree clean:
# SHIMCAST_UPDATE_SCREENSHOTS=1 make test
DOCS_SCREENSHOTS = Path(__file__).resolve().parents[2] / "docs" / "screenshots"


def shown(value: float, label: str) -> str:
    """A backlash as format.js shows it in arc-seconds or µm: 2 decimals below 10, 1 from 10 on."""
    return f"{value:.2f}{label}" if abs(value) < 10 else f"{value:.1f}{label}"


def arcsec_text(deg: float) -> str:
    """The dashboard's default display of an angle: arc-seconds."""
    return shown(deg * 3600, "″")


def visible_serials(page) -> list[str]:
    return page.eval_on_selector_all(
        "#fleet-body tr.head-first", "rows => rows.map(r => r.dataset.serial)"
    )


def post_readings_above_limit(server, serial: str, axis: str, backlash_deg: float) -> None:
    now = datetime.now(UTC)
    rows = [
        {
            "measured_at": (now - timedelta(hours=5 - i)).isoformat(),
            "backlash_deg": backlash_deg,
            "method": "laser_interferometer",
        }
        for i in range(5)
    ]
    response = server.api(
        "POST",
        f"/api/v1/heads/{serial}/axes/{axis}/backlash",
        "ingest",
        json={"measurements": rows},
    )
    assert response.status_code == 201, response.text


def test_fleet_lists_heads_and_filters(tab, server):
    heads = server.get("/api/v1/heads?limit=100")["items"]
    tab.open("/")
    page = tab.page
    assert sorted(visible_serials(page)) == sorted(h["serial"] for h in heads)
    assert page.locator("#fleet-body tr").count() == sum(len(h["axes"]) for h in heads)
    # Each status chip carries its word, not only its colour.
    for row in page.locator("#fleet-body tr").all():
        assert row.locator(".chip[data-status]").inner_text() == row.get_attribute("data-status")

    # A head another test on this server made may have no site: filter by one that is set.
    site = next(h["site"] for h in heads if h["site"])
    page.select_option("#f-site", site)
    tab.settle()
    expected = {h["serial"] for h in server.get(f"/api/v1/heads?site={site}")["items"]}
    assert set(visible_serials(page)) == expected
    # The address follows the filter (replaceState after the list is drawn): wait for it, as a
    # loaded machine may draw before it writes the address.
    page.wait_for_function("location.search.includes('site=')", timeout=10_000)
    page.click("#f-clear")

    status = max((h["status"] for h in heads), key=STATUS_RANK.get)
    page.select_option("#f-status", status)
    tab.settle()
    expected = {h["serial"] for h in server.get(f"/api/v1/heads?status={status}")["items"]}
    assert set(visible_serials(page)) == expected
    page.click("#f-clear")
    tab.settle()

    page.fill("#f-q", "0002")
    page.wait_for_function("document.querySelectorAll('#fleet-body tr.head-first').length === 1")
    assert visible_serials(page) == ["DSH-0002"]

    def load(h):
        # A head another test on this server made may have no readings yet: it sorts last.
        return max(
            (a["backlash_deg"] / a["limit_deg"] for a in h["axes"] if a["backlash_deg"]),
            default=0.0,
        )

    page.click("#f-clear")
    tab.settle()
    page.select_option("#f-sort", "backlash")
    tab.settle()
    assert visible_serials(page)[0] == max(heads, key=load)["serial"]

    # Default sort: by the earliest due date, overdue first.
    page.select_option("#f-sort", "due")
    tab.settle()
    first = visible_serials(page)[0]
    first_head = next(h for h in heads if h["serial"] == first)
    if any(h["status"] == "overdue" for h in heads):
        assert first_head["status"] == "overdue"
    # Due-date chart: one row per axis due (or overdue) within 12 months, soonest P50 first.
    now = datetime.now(UTC)
    due = sorted(
        (now if a["status"] == "overdue" else datetime.fromisoformat(a["due_p50"]), h["serial"])
        for h in heads
        for a in h["axes"]
        if a["status"] == "overdue"
        or (a["due_p50"] and datetime.fromisoformat(a["due_p50"]) < now + timedelta(days=365))
    )
    rows = page.evaluate("document.getElementById('timeline').data[1].y")
    assert len(rows) == len(due)
    assert [r.split()[0] for r in rows] == [serial for _, serial in due]
    assert tab.errors == []


def test_fleet_totals_are_the_servers_and_filter_by_status(tab, server):
    summary = server.get("/api/v1/fleet/summary")
    tab.open("/")
    page = tab.page
    shown = page.eval_on_selector_all(
        "#fleet-totals button[data-status]",
        "bs => bs.map(b => [b.dataset.status, b.querySelector('.n').textContent])",
    )
    assert shown == [[s, str(n)] for s, n in summary["by_status"].items() if n]
    status = shown[0][0]
    page.click(f"#fleet-totals button[data-status={status}]")
    tab.settle()
    want = server.get(f"/api/v1/heads?status={status}&sort=due")["items"]
    assert visible_serials(page) == [h["serial"] for h in want]
    assert page.input_value("#f-status") == status and f"status={status}" in page.url
    counts = page.inner_text("#counts")
    assert str(len(want)) in counts and str(summary["heads"]) in counts
    page.click(f"#fleet-totals button[data-status={status}]")  # again: the filter is off
    tab.settle()
    assert len(visible_serials(page)) == summary["heads"]
    assert tab.errors == []


def test_head_page_shows_both_axes(tab, server):
    head = server.get("/api/v1/heads/DSH-0001")
    tab.open("/heads/DSH-0001")
    page = tab.page
    assert page.locator(".axis-card").count() == len(head["axes"])
    for axis in head["axes"]:
        card = page.locator(f'.axis-card[data-axis="{axis["name"]}"]')
        assert card.locator(".chip[data-status]").inner_text() == axis["status"]
        n = page.evaluate(f"document.getElementById('trend-{axis['name']}').data.length")
        history = server.get(f"/api/v1/heads/DSH-0001/axes/{axis['name']}/history")
        assert n == 4 + (1 if history["fan"] else 0)
    # One row per field of core.drive.DRIVE and the 2 derived rows.
    assert page.locator("#drive tbody tr").count() == len(DRIVE) + 2
    n_adjust = sum(
        server.get(f"/api/v1/heads/DSH-0001/axes/{a['name']}/adjustments?limit=12")["total"]
        for a in head["axes"]
    )
    assert page.locator("#adjustments tr").count() == min(max(n_adjust, 1), 12)
    assert tab.errors == []


def test_axis_page_draws_expected_traces(tab, server):
    base = "/api/v1/heads/DSH-0001/axes/A"
    history = server.get(f"{base}/history")
    tab.open("/heads/DSH-0001/axes/A")
    page = tab.page
    methods = sorted(set(history["readings"]["method"]))
    expected = (
        2  # ±2σ band, smoothed estimate
        + len(methods)
        + (2 if history["fan"] else 0)
        + 1  # limit
        + (1 if history["adjustments"] else 0)
        + (1 if any(history["readings"]["suspect"]) else 0)
    )
    data = page.evaluate(
        "document.getElementById('trend').data.map(t => ({name: t.name, n: t.x.length,"
        " method: typeof t.meta === 'string' ? t.meta : null,"
        " symbols: t.marker && Array.isArray(t.marker.symbol) ? t.marker.symbol : null}))"
    )
    assert len(data) == expected
    assert page.locator("#trend .scatterlayer .trace").count() == expected
    # Outliers are hollow: as many "-open" symbols per method as the API flags.
    readings = history["readings"]
    reading_traces = [t for t in data if t["method"] not in (None, "suspect")]
    assert sorted(t["method"] for t in reading_traces) == methods
    for trace in reading_traces:
        method = trace["method"]
        outliers = sum(
            1
            for m, o in zip(readings["method"], readings["outlier"], strict=True)
            if m == method and o
        )
        assert sum(s.endswith("-open") for s in trace["symbols"]) == outliers
        assert trace["n"] == readings["method"].count(method)
    # Due date P50 line and P10–P90 span, adjustments as vertical lines.
    shapes = page.evaluate("document.getElementById('trend').layout.shapes.length")
    due = history["forecast"]["due"]
    n_due = (2 if due and due["p10"] and due["p90"] else 1) if due and due["p50"] else 0
    assert shapes == n_due + len(history["adjustments"]) + len(history["steps"])
    if history["friction"]:
        assert page.evaluate("document.getElementById('friction').data.length") == 3
    # Shim card from GET .../shim.
    shim = server.get(f"{base}/shim")
    card = page.locator("#shim-body").inner_text()
    assert f"{shim['shim_now_mm']:.3f} mm → {shim['shim_new_mm']:.3f} mm" in card
    # ISO 230-2: latest run's figures, and the past runs' B and A.
    runs = server.get(f"{base}/positioning")["items"]
    assert page.locator("#positioning-section").is_visible()
    assert page.evaluate("document.getElementById('pos-chart').data.length") == 4
    assert page.evaluate("document.getElementById('pos-trend').data[0].x.length") == len(runs)
    b_text = page.locator('[data-figure="B"]').inner_text()
    assert b_text == arcsec_text(runs[0]["figures"]["reversal_value_deg"])
    assert tab.errors == []


def test_suspect_readings_are_shown_awaiting_confirmation(tab, server, tmp_path):
    # Issue case 2 on a new head: an established estimate, then a laser reading far above it.
    response = server.api("POST", "/api/v1/heads", "admin", json={"serial": "DSH-0900"})
    assert response.status_code == 201, response.text
    base = "/api/v1/heads/DSH-0900/axes/C"
    now = datetime.now(UTC)
    rows = [
        {
            "measured_at": (now - timedelta(days=200 - 10 * i)).isoformat(),
            "backlash_deg": 0.0020 + 0.000005 * 10 * i,
            "method": "laser_interferometer",
        }
        for i in range(20)
    ]
    spike = {
        "measured_at": (now - timedelta(hours=1)).isoformat(),
        "backlash_deg": 0.0046,
        "method": "laser_interferometer",
    }
    response = server.api("POST", f"{base}/backlash", "ingest", json={"measurements": rows})
    assert response.json() == {"accepted": 20, "duplicates": 0, "suspect": [], "outliers": []}
    response = server.api("POST", f"{base}/backlash", "ingest", json={"measurements": [spike]})
    assert response.status_code == 201, response.text
    assert response.json()["suspect"] == [0]
    forecast = server.get(f"{base}/forecast")
    assert forecast["status"] == "review" and forecast["n_suspects"] == 1
    tab.open("/heads/DSH-0900/axes/C")
    page = tab.page
    names = page.evaluate("document.getElementById('trend').data.map(t => t.name)")
    assert "suspect, awaiting confirmation" in names
    note = page.locator("[data-testid=review-note]")
    assert note.is_visible() and "awaits confirmation" in note.inner_text()
    assert "wear accelerating: " in page.locator("#trend-note").inner_text()
    page.screenshot(path=str(tmp_path / "axis-suspect.png"), full_page=True)
    if os.environ.get("SHIMCAST_SUSPECT_SCREENSHOT"):
        page.screenshot(path=os.environ["SHIMCAST_SUSPECT_SCREENSHOT"], full_page=True)
    assert tab.errors == []


def test_positioning_hidden_without_runs(tab, server):
    assert server.get("/api/v1/heads/DSH-0002/axes/C/positioning")["total"] == 0
    tab.open("/heads/DSH-0002/axes/C")
    assert not tab.page.locator("#positioning-section").is_visible()
    assert tab.errors == []


def test_unit_switch_scales_and_persists(tab, server):
    """Arc-seconds by default; degrees and µm at the pitch circle (δ = β·r_p) on the switch."""
    import math

    axis = server.get("/api/v1/heads/DSH-0001/axes/A")
    limit, r_p = axis["limit_deg"], axis["wheel_pitch_radius_mm"]
    tab.open("/heads/DSH-0001/axes/A")
    page = tab.page
    y_limit = "document.getElementById('trend').data.find(t => t.name === 'limit').y[0]"
    assert page.evaluate(y_limit) == pytest.approx(limit * 3600)
    assert "″" in page.locator("#axis-sub").inner_text()
    page.click('.unit-switch button[data-unit="deg"]')
    page.wait_for_function(f"{y_limit} < 1")
    assert page.evaluate(y_limit) == pytest.approx(limit)
    assert f"{limit:.4f}°" in page.locator("#axis-sub").inner_text()
    page.click('.unit-switch button[data-unit="um"]')
    um = limit * math.pi / 180 * r_p * 1000
    page.wait_for_function(f"Math.abs({y_limit} - {um}) < 1e-6")
    assert "µm" in page.locator("#axis-sub").inner_text()
    assert "µm" in page.locator("#shim-body").inner_text()
    assert "µm" in page.locator("label[for=adj-before]").inner_text()
    # The choice persists, and every page follows it: fleet table, head cards, drive table.
    tab.open("/")
    row = page.locator("#fleet-body tr[data-serial='DSH-0001'][data-axis='A']")
    expected = axis["backlash_deg"] * math.pi / 180 * r_p * 1000
    # The demo's value moves with the time the fleet is generated, across format.js's 10 µm edge.
    assert row.locator("td.num").first.inner_text().startswith(shown(expected, " µm"))
    tab.open("/heads/DSH-0001")
    assert "µm" in page.locator(".axis-card[data-axis=A] .big").inner_text()
    assert "µm" in page.locator("#drive tr[data-field=backlash_limit_deg]").inner_text()
    page.click('.unit-switch button[data-unit="arcsec"]')
    big = "document.querySelector('.axis-card[data-axis=A] .big').textContent"
    page.wait_for_function(f"{big}.includes('″')")
    assert tab.errors == []


def test_recording_an_adjustment_reaches_the_api(tab, server):
    path = "/api/v1/heads/DSH-0003/axes/C/adjustments"
    before = server.get(path)["total"]
    tab.open("/heads/DSH-0003/axes/C")
    page = tab.page
    # Without a key the form asks for one and stores nothing.
    page.fill("#adj-shim", "-0.007")
    page.click("#adj-form button[type=submit]")
    assert page.locator("dialog[open]").count() == 1
    page.click("#signin-cancel")
    assert server.get(path)["total"] == before
    tab.sign_in(server.keys["maintain"])
    page.fill("#adj-shim", "-0.007")
    page.fill("#adj-before", "17.64")  # arc-seconds, the default unit
    page.fill("#adj-after", "2.88")
    page.fill("#adj-tech", "Browser Test")
    page.click("#adj-form button[type=submit]")
    page.wait_for_selector("#adj-msg.success")
    after = server.get(path)
    assert after["total"] == before + 1
    newest = after["items"][0]
    assert newest["shim_change_mm"] == pytest.approx(-0.007)
    assert newest["backlash_before_deg"] == pytest.approx(0.0049)
    assert newest["backlash_after_deg"] == pytest.approx(0.0008)
    assert newest["technician"] == "Browser Test"
    page.wait_for_function("document.body.dataset.ready === '1'")
    assert tab.errors == []


def test_csv_with_a_bad_row_shows_it_and_stores_nothing(tab, server):
    path = "/api/v1/heads/DSH-0004/axes/A/backlash"
    before = server.get(path)["total"]
    tab.open("/heads/DSH-0004/axes/A")
    page = tab.page
    tab.sign_in(server.keys["ingest"])
    day = (datetime.now(UTC) - timedelta(days=2)).date().isoformat()
    bad = (
        "Date/Time;Backlash [arcsec];Temperature [°C]\n"
        f"{day} 08:00:00;14,2;21,0\n"
        f"{day} 09:00:00;abc;21,2\n"
        f"{day} 10:00:00;14,8;21,4\n"
    )
    page.set_input_files(
        "#csv-file", files=[{"name": "run.csv", "mimeType": "text/csv", "buffer": bad.encode()}]
    )
    page.wait_for_selector("#csv-preview tr.bad")
    bad_rows = page.locator("#csv-preview tr.bad")
    assert bad_rows.count() == 1
    assert bad_rows.get_attribute("data-line") == "3"
    assert "not a number" in bad_rows.inner_text()
    assert page.locator("#csv-upload").is_disabled()
    assert "line 3" in page.locator("#csv-msg").inner_text()
    assert server.get(path)["total"] == before

    good = bad.replace("abc", "15,1")
    page.set_input_files(
        "#csv-file", files=[{"name": "run.csv", "mimeType": "text/csv", "buffer": good.encode()}]
    )
    page.wait_for_function("!document.getElementById('csv-upload').disabled")
    page.select_option("#csv-method", "rotary_calibrator")
    page.click("#csv-upload")
    page.wait_for_selector("#csv-msg.success")
    stored = server.get(f"{path}?limit=3")
    assert stored["total"] == before + 3
    assert {r["method"] for r in stored["items"]} == {"rotary_calibrator"}
    assert sorted(r["backlash_deg"] for r in stored["items"]) == pytest.approx(
        [14.2 / 3600, 14.8 / 3600, 15.1 / 3600]
    )
    assert tab.errors == []


def test_server_422_rows_map_back_to_csv_lines(tab, server):
    """The server's loc ["body","measurements",i,field] names the i-th row that was sent."""
    tab.open("/heads/DSH-0004/axes/C")
    detail = server.api(
        "POST",
        "/api/v1/heads/DSH-0004/axes/C/backlash",
        "ingest",
        json={
            "measurements": [
                {"measured_at": "2026-01-01T00:00:00Z", "backlash_deg": 0.001, "method": "ballbar"},
                {"measured_at": "2026-01-02T00:00:00Z", "backlash_deg": 2.0, "method": "ballbar"},
            ]
        },
    )
    assert detail.status_code == 422
    mapped = tab.page.evaluate(
        """async (detail) => {
          const {serverRowErrors} = await import('/static/js/csv.js');
          const rows = [{line: 2}, {line: 5}];
          const {byRow} = serverRowErrors(detail, rows);
          return [...byRow.entries()].map(([row, errors]) => [row.line, errors[0].field]);
        }""",
        detail.json()["detail"],
    )
    assert mapped == [[5, "backlash_deg"]]
    assert tab.errors == []


def test_acknowledging_an_alert_reaches_the_api(tab, server):
    post_readings_above_limit(server, "DSH-0002", "A", 0.012)
    firing = server.get("/api/v1/alerts?serial=DSH-0002&axis=A&status=firing")["items"]
    assert firing, "readings above the limit should fire an alert"
    alert = firing[0]
    tab.open("/heads/DSH-0002/axes/A")
    page = tab.page
    tab.sign_in(server.keys["maintain"])
    item = page.locator(f'#alerts li[data-alert-id="{alert["id"]}"]')
    item.locator("input.ack-note").fill("shim ordered")
    item.locator("button[data-ack]").click()
    page.wait_for_selector(f'#alerts li[data-alert-id="{alert["id"]}"][data-status="acknowledged"]')
    assert server.get(f"/api/v1/alerts/{alert['id']}")["status"] == "acknowledged"
    assert tab.errors == []


def test_alert_badge_updates_live_from_sse(tab, server):
    tab.open("/")
    page = tab.page
    page.wait_for_function("document.body.dataset.live === '1'", timeout=10_000)
    page.wait_for_function("!document.getElementById('alert-badge').classList.contains('hidden')")
    page.evaluate("window.__sameDocument = true")
    count = "document.querySelector('[data-testid=alert-badge-count]').textContent"
    before = int(page.evaluate(count))
    assert before == server.get("/api/v1/alerts?status=firing&limit=1")["total"]
    row_alerts = "#fleet-body tr[data-serial='DSH-0003'][data-axis='A'] .alerts-n"
    row_before = int(page.locator(row_alerts).get_attribute("data-alerts"))
    api_before = server.get("/api/v1/heads/DSH-0003")["axes"][0]["open_alerts"]
    assert row_before == api_before
    post_readings_above_limit(server, "DSH-0003", "A", 0.013)
    page.wait_for_function(f"Number({count}) > {before}", timeout=10_000)
    page.wait_for_function(
        f'Number(document.querySelector("{row_alerts}").dataset.alerts) > {row_before}',
        timeout=10_000,
    )
    assert page.evaluate("window.__sameDocument") is True
    after = server.get("/api/v1/alerts?status=firing&limit=1")["total"]
    page.wait_for_function(f"Number({count}) === {after}")
    assert tab.errors == []


PAGES = {
    "fleet": "/",
    "head": "/heads/DSH-0001",
    "axis": "/heads/DSH-0001/axes/A",
    "alerts": "/alerts",
    "jobs": "/jobs",
    "sources": "/sources",
}


@pytest.mark.parametrize("lang", ["en", "de"])
@pytest.mark.parametrize("size", [(1366, 900), (768, 1024)], ids=["desktop", "tablet"])
def test_screenshots(chromium, server, size, lang, tmp_path):
    """Every page at 1366 and 768 wide, in English (``fleet-1366.png``) and German
    (``fleet-1366-de.png``): the browser's language chooses the pages' language."""
    from conftest import Tab

    update = os.environ.get("SHIMCAST_UPDATE_SCREENSHOTS") == "1"
    screenshots = DOCS_SCREENSHOTS if update else tmp_path
    screenshots.mkdir(parents=True, exist_ok=True)
    context = chromium.new_context(
        viewport={"width": size[0], "height": size[1]},
        locale={"en": "en-GB", "de": "de-DE"}[lang],
    )
    try:
        tab = Tab(context.new_page(), server.base_url)
        for name, path in PAGES.items():
            tab.open(path)
            assert tab.page.evaluate("document.documentElement.lang") == lang
            # Nothing wider than the viewport except inside the scrollable table wrapper.
            overflow = tab.page.evaluate("document.documentElement.scrollWidth")
            assert overflow <= size[0], f"{name} is {overflow} px wide at {size[0]}"
            out = screenshots / f"{name}-{size[0]}{'' if lang == 'en' else '-' + lang}.png"
            tab.page.screenshot(path=str(out), full_page=True)
            assert 10_000 < out.stat().st_size < 1_500_000
        assert tab.errors == []
    finally:
        context.close()


def test_stored_markup_is_shown_as_text_not_run(tab, server):
    # Names, technicians and notes come from other users and gateways: they must never execute.
    payload = '<img src=x onerror="window.__xss=1">'
    serial = "XSS-1"
    response = server.api(
        "POST",
        "/api/v1/heads",
        "admin",
        json={"serial": serial, "name": payload, "machine": payload, "site": payload},
    )
    assert response.status_code == 201, response.text
    adjustment = {
        "performed_at": (datetime.now(UTC) - timedelta(days=1)).isoformat(),
        "shim_change_mm": -0.004,
        "technician": payload,
        "note": payload,
    }
    assert (
        server.api(
            "POST", f"/api/v1/heads/{serial}/axes/A/adjustments", "maintain", json=adjustment
        ).status_code
        == 201
    )
    for path in ("/", f"/heads/{serial}", f"/heads/{serial}/axes/A"):
        tab.open(path)
        assert tab.page.evaluate("window.__xss === undefined"), path
        assert tab.page.locator("img[src=x]").count() == 0, path
    tab.open(f"/heads/{serial}")
    assert payload in tab.page.inner_text("body")
    assert tab.errors == []


def test_markup_in_a_serial_site_note_or_job_is_text(tab, server):
    # Every interpolation of html`…` (format.js) is escaped: a serial typed into the address bar,
    # a site name, an acknowledgement note and a job's note and assignee render as their text.
    payload = '<img src=x onerror="window.__xss=1">'
    serial = "XSS-2"
    response = server.api(
        "POST", "/api/v1/heads", "admin", json={"serial": serial, "name": "n", "site": payload}
    )
    assert response.status_code == 201, response.text
    post_readings_above_limit(server, serial, "A", 0.012)
    firing = server.get(f"/api/v1/alerts?serial={serial}&axis=A&status=firing")["items"]
    assert firing, "readings above the limit should fire an alert"
    ack = server.api(
        "POST", f"/api/v1/alerts/{firing[0]['id']}/ack", "maintain", json={"note": payload}
    )
    assert ack.status_code == 200, ack.text
    job = server.api(
        "POST",
        f"/api/v1/heads/{serial}/axes/A/jobs",
        "maintain",
        json={
            "planned_for": (datetime.now(UTC) + timedelta(days=3)).isoformat(),
            "note": payload,
            "assignee": payload,
        },
    )
    assert job.status_code == 201, job.text
    tab.open(f"/?site={quote(payload)}")
    assert tab.page.input_value("#f-site") == payload
    assert serial in visible_serials(tab.page)  # XSS-1 of the test above shares the site
    for path in (f"/heads/{serial}", f"/heads/{serial}/axes/A"):
        tab.open(path)
        tab.page.wait_for_selector("#alerts li[data-alert-id]")
        assert f"“{payload}”" in tab.page.inner_text("#alerts"), path
        assert payload in tab.page.inner_text("#jobs"), path
        assert tab.page.evaluate("window.__xss === undefined"), path
        assert tab.page.locator("img[src=x]").count() == 0, path
    # An axis page for a serial that cannot exist: the not-found line shows the serial as text.
    tab.open(f"/heads/{quote(payload, safe='')}/axes/A")
    assert payload in tab.page.inner_text("#axis-sub")
    assert tab.page.evaluate("window.__xss === undefined")
    assert tab.page.locator("img[src=x]").count() == 0
    assert tab.errors == [] or all("404" in e for e in tab.errors), tab.errors


AXIS = "/api/v1/heads/DSH-0001/axes/A"
SECOND_READS = [
    # What the axis page waits for before it is drawn, started by prefetch.js as soon as the
    # axis read is answered (the features, which say whether jobs and alerts exist, are in the
    # page), not after the modules and the first reads (issue 24).
    f"{AXIS}/backlash?limit=10",
    "/api/v1/jobs?limit=100&serial=DSH-0001&axis=A&status=open",
    "/api/v1/jobs?limit=10&serial=DSH-0001&axis=A&status=done",
    "/api/v1/jobs?limit=5&serial=DSH-0001&axis=A&status=cancelled",
    "/api/v1/alerts?serial=DSH-0001&limit=20&axis=A",
    "/api/v1/sources?serial=DSH-0001",
]
FIRST_READS = {
    "fleet": [
        "/api/v1/fleet/summary?due_limit=40&horizon_days=365",
        "/api/v1/heads?sort=due&limit=200&offset=0",
        "/api/v1/jobs?status=open&limit=1000",
    ],
    "head": ["/api/v1/heads/DSH-0001"],
    "alerts": [],
    "jobs": [],
    "sources": [],
    "axis": [
        AXIS,
        f"{AXIS}/history",
        f"{AXIS}/shim",
        f"{AXIS}/positioning?limit=20",
        *SECOND_READS,
    ],
}


@pytest.mark.parametrize("name", list(PAGES))
def test_every_prefetched_read_is_used(tab, name):
    # prefetch.js starts the first reads; the page asks for the same paths (one definition,
    # window.shimcastPages), so api.js takes each response over instead of fetching again.
    tab.open(PAGES[name])
    assert tab.page.evaluate("Object.keys(window.shimcastPrefetch)") == []
    resources = tab.page.evaluate(
        "performance.getEntriesByType('resource')"
        ".map(e => [new URL(e.name), e.startTime, e.responseEnd])"
        ".map(([u, t, end]) => [u.pathname + u.search, t, end])"
    )
    started = [path for path, _, _ in resources]
    # The modules run once the page is parsed (domInteractive); the inline script while it is.
    parsed = tab.page.evaluate("performance.getEntriesByType('navigation')[0].domInteractive")
    for path in FIRST_READS[name]:
        # The head page reads its head once more when it draws (refreshAll).
        twice = name == "head" and path.startswith("/api/")
        assert started.count(path) == (2 if twice else 1), (path, started)
        # The first reads are started by the page's inline script, not by a module; the axis
        # page's second reads once the axis read is answered (prefetch.js ``after``).
        start = min(t for p, t, _ in resources if p == path)
        if path in SECOND_READS:
            axis_in = min(end for p, _, end in resources if p == AXIS)
            assert axis_in <= start + 1, (path, start, axis_in)
        else:
            assert start < parsed, (path, start, parsed)
    # The features are written into the page: never asked for.
    assert "/dashboard/features.json" not in started, started
    assert tab.errors == []


def test_axis_page_second_reads_do_not_wait_for_the_history(tab):
    # Held back, the 10-year history would hold up everything else the page waits for, had the
    # page asked for those reads itself after its first reads; prefetch.js asks at once.
    page = tab.page
    held, asked = [], []
    page.route(lambda url: url.endswith(f"{AXIS}/history"), held.append)
    page.on("request", lambda r: asked.append(r.url.removeprefix(tab.base_url)))
    page.goto(tab.base_url + PAGES["axis"])
    page.wait_for_function("window.shimcastPages !== undefined")
    deadline = time.monotonic() + 20
    while not set(SECOND_READS) <= set(asked) and time.monotonic() < deadline:
        page.wait_for_timeout(100)
    assert held, "the axis page asks for its history"
    assert set(SECOND_READS) <= set(asked), asked
    assert page.evaluate("document.body.dataset.ready") is None
    for route in held:
        route.continue_()
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=20_000)
    assert page.evaluate("Object.keys(window.shimcastPrefetch)") == []
    assert tab.errors == []


def test_pages_carry_the_features_answer(tab, server):
    # The JSON block the server writes into every page is GET /dashboard/features.json's answer.
    answer = server.get("/dashboard/features.json")
    assert answer
    for path in PAGES.values():
        tab.open(path)
        inline = tab.page.evaluate("JSON.parse(document.getElementById('shimcast-features').text)")
        assert inline == answer, path
        assert tab.page.evaluate("window.shimcastPages.features") == inline


def test_fleet_page_loads_plotly_after_its_table(tab):
    # The table and status counts first (tableReady); plotly.js, over a second to compile on a
    # cold cache, only then, for the chart, whose place is kept meanwhile (bench/scale.py).
    tab.open("/")
    page = tab.page
    table_ms = float(page.evaluate("document.body.dataset.tableReadyMs"))
    starts = page.evaluate(
        "performance.getEntriesByType('resource')"
        ".filter(e => e.name.includes('/static/vendor/plotly-basic-')).map(e => e.startTime)"
    )
    assert len(starts) == 1 and starts[0] >= table_ms, (starts, table_ms)
    assert float(page.evaluate("document.body.dataset.readyMs")) >= table_ms
    assert page.evaluate("document.getElementById('timeline').data.length") >= 2
    assert page.get_attribute("#timeline", "data-loading") is None
    assert tab.errors == []


def test_fleet_table_does_not_wait_for_the_jobs_read_nor_for_prefetch_js(tab):
    # The open jobs are the chart's (its job markers): the table is painted while their read is
    # held back, and the chart is drawn once it is answered. The first reads are started by
    # prefetch.js written into the page, not fetched after it (docs/benchmarks-dashboard.md).
    page = tab.page
    held = []
    page.route(lambda url: "/api/v1/jobs?" in url, held.append)
    page.goto(tab.base_url + "/")
    page.wait_for_function("document.body.dataset.tableReady === '1'", timeout=20_000)
    assert held, "the fleet page asks for the open jobs"
    assert page.locator("#fleet-body tr[data-serial]").count() > 0
    assert page.evaluate("document.body.dataset.ready") is None  # the chart waits for them
    for route in held:
        route.continue_()
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=20_000)
    assert page.evaluate("document.getElementById('timeline').data.length") >= 2
    assert not page.evaluate(
        "performance.getEntriesByType('resource').some(e => e.name.includes('prefetch.js'))"
    )
    assert tab.errors == []


def test_fleet_first_screen_shows_the_table_beside_a_tall_chart(tab):
    # 40 due axes make the chart 950 px tall: it scrolls in its box, so at 1366×900 the filters,
    # the status counts and the first head are on the first screen when the table is ready,
    # not below a chart that is still loading.
    page = tab.page
    page.set_viewport_size({"width": 1366, "height": 900})
    tab.open("/")
    page.evaluate("document.getElementById('timeline').style.height = '950px'")
    box = page.evaluate(
        "(() => { const r = document.querySelector('.chart-scroll').getBoundingClientRect();"
        " return [r.height, document.querySelector('.chart-scroll').scrollHeight]; })()"
    )
    assert box[0] <= 380 < box[1], box
    first_row = page.evaluate(
        "document.querySelector('#fleet-body tr').getBoundingClientRect().bottom"
    )
    totals = page.evaluate("document.getElementById('fleet-totals').getBoundingClientRect().top")
    assert totals < first_row <= 900, (totals, first_row)
    assert tab.errors == []


def shim_to_change(server) -> tuple[str, dict]:
    """An axis page and its GET …/shim where the card offers a shim change (one step or more)."""
    for head in server.get("/api/v1/heads?limit=100")["items"]:
        for axis in head["axes"]:
            path = f"/heads/{head['serial']}/axes/{axis['name']}"
            response = server.api("GET", f"/api/v1{path}/shim")
            if response.status_code != 200:
                continue
            shim = response.json()
            if shim["remove_deg"] > 0 and abs(shim["shim_change_mm"]) >= shim["step_mm"]:
                return path, shim
    raise AssertionError("the demo fleet has no axis with a shim change to make")


def test_shim_card_fills_the_adjustment_form_before_and_after_a_redraw(tab, server):
    """The card's button, bound once on the card (not on each drawing of it), puts the shim
    change and the backlash now into the adjustment form, also after a unit switch redrew it."""
    path, shim = shim_to_change(server)
    tab.open(path)
    page = tab.page
    page.click("#shim-use")
    assert page.input_value("#adj-shim") == f"{shim['shim_change_mm']:.3f}"
    assert float(page.input_value("#adj-before")) == pytest.approx(
        shim["backlash_deg"] * 3600, rel=1e-3
    )
    page.fill("#adj-shim", "")
    page.click('.unit-switch button[data-unit="deg"]')
    # The header and the card are drawn in one go: the header in degrees, the card redrawn.
    page.wait_for_function("!document.getElementById('axis-sub').innerText.includes('″')")
    page.click("#shim-use")
    assert page.input_value("#adj-shim") == f"{shim['shim_change_mm']:.3f}"
    assert float(page.input_value("#adj-before")) == pytest.approx(shim["backlash_deg"], rel=1e-3)
    assert tab.errors == []
