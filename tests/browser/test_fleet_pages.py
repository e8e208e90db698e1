"""The fleet-wide pages (/alerts, /jobs, /sources), voiding a reading from the axis page, the
empty states, the sign-in dialog that resumes the click, and feedback on every action.

Each test makes heads of its own (serials and a site nobody else uses) and filters by them, so
the shared demo server's other heads and alerts do not matter; no test reads the clock's hour."""

import re
from datetime import UTC, datetime, timedelta

import pytest
from test_dashboard import post_readings_above_limit
from test_workflow_ui import make_head, post_readings

pytestmark = pytest.mark.browser


def ids_of(page, selector: str, key: str) -> list[str]:
    """``data-<key>`` of every element ``selector`` matches, in page order."""
    return page.eval_on_selector_all(selector, f"l => l.map(e => e.dataset.{key})")


def toast(page, starts: str) -> str:
    """The action's confirmation, once the toast says something starting with ``starts`` (an
    earlier one may still be shown)."""
    page.wait_for_function(
        "s => { const el = document.getElementById('toast');"
        " return el && !el.hidden && el.textContent.startsWith(s); }",
        arg=starts,
        timeout=10_000,
    )
    return page.inner_text("#toast")


def test_alerts_page_filters_links_and_bulk_acknowledge(tab, server):
    site = "Alerts-Site"
    for serial in ("ALP-1", "ALP-2"):
        make_head(server, serial, site=site)
        post_readings(server, serial, "A", [90, 60, 30, 10])
        post_readings_above_limit(server, serial, "A", 0.012)
    mine = [
        a
        for a in server.get("/api/v1/alerts?status=firing&limit=1000")["items"]
        if a["site"] == site
    ]
    assert len(mine) >= 2
    page = tab.page
    tab.open(f"/alerts?site={site}")
    assert page.input_value("#f-site") == site
    rows = page.locator("#alert-list li[data-alert-id]")
    assert rows.count() == len(mine)
    hrefs = set(page.eval_on_selector_all("#alert-list a.axis-link", "l => l.map(a => a.pathname)"))
    assert hrefs == {"/heads/ALP-1/axes/A", "/heads/ALP-2/axes/A"}
    # The header's alert badge opens this page.
    assert page.get_attribute("#alert-badge", "href") == "/alerts"
    # A severity filter keeps only that severity, and the address remembers it.
    severity = mine[0]["severity"]
    page.select_option("#f-severity", severity)
    shown = ids_of(page, "#alert-list li[data-alert-id]", "severity")
    assert shown and set(shown) == {severity}
    assert f"severity={severity}" in page.url
    page.click("#f-clear")
    tab.open(f"/alerts?site={site}")
    # Bulk acknowledge: sign in when asked, the click goes on; one request for all.
    page.check("#alert-list .ack-all")
    page.click("#alert-list button[data-ack-selected]")
    page.wait_for_selector("dialog[open] #signin-key")
    page.fill("#signin-key", server.keys["maintain"])
    page.click("#signin-form button[type=submit]")
    assert toast(page, f"{len(mine)} alerts") == f"{len(mine)} alerts acknowledged."
    page.wait_for_function(
        "document.querySelectorAll('#alert-list li[data-status=firing]').length === 0",
        timeout=10_000,
    )
    statuses = {a["status"] for a in server.get("/api/v1/alerts?serial=ALP-1")["items"]}
    assert statuses == {"acknowledged"}
    # Acknowledged alerts are still open: the "not yet acknowledged" filter says none match.
    page.select_option("#f-state", "firing")
    assert "No open alert matches" in page.inner_text("#alert-list")
    page.select_option("#f-state", "acknowledged")
    assert page.locator("#alert-list li[data-alert-id]").count() == len(mine)
    page.select_option("#f-silenced", "yes")
    assert "No open alert matches" in page.inner_text("#alert-list")
    assert tab.errors == []


def test_jobs_page_filters_reschedule_complete_and_history(tab, server):
    if not server.get("/dashboard/features.json").get("jobs"):
        pytest.skip("this server has no jobs API")
    site = "Jobs-Site"
    now = datetime.now(UTC)
    plans = {"JBP-1": (-3, "Rossi"), "JBP-2": (40, "Weber")}
    ids = {}
    for serial, (days, assignee) in plans.items():
        make_head(server, serial, site=site)
        post_readings(server, serial, "A", [90, 60, 30, 10])
        body = {"planned_for": (now + timedelta(days=days)).isoformat(), "assignee": assignee}
        r = server.api("POST", f"/api/v1/heads/{serial}/axes/A/jobs", "maintain", json=body)
        assert r.status_code == 201, r.text
        ids[serial] = r.json()["id"]
    page = tab.page
    tab.open(f"/jobs?site={site}")
    items = page.locator("#job-list li[data-job-id]")
    assert items.count() == 2
    # Soonest first; the one planned three days ago is marked and explained.
    order = ids_of(page, "#job-list li[data-job-id]", "jobId")
    assert order == [str(ids["JBP-1"]), str(ids["JBP-2"])]
    past = page.locator(f'#job-list li[data-job-id="{ids["JBP-1"]}"]')
    assert past.get_attribute("data-past") == "1"
    assert "complete it if the work was done" in past.inner_text()
    assert (
        page.locator(f'#job-list li[data-job-id="{ids["JBP-2"]}"] [data-testid=job-past]').count()
        == 0
    )
    assert (
        page.get_attribute(f'li[data-job-id="{ids["JBP-1"]}"] a.axis-link', "href")
        == "/heads/JBP-1/axes/A"
    )
    # Filters: assignee, planned in the past.
    page.select_option("#f-assignee", "Weber")
    assert page.locator("#job-list li[data-job-id]").count() == 1
    page.select_option("#f-assignee", "")
    page.check("#f-past")
    assert order[:1] == ids_of(page, "#job-list li[data-job-id]", "jobId")
    page.uncheck("#f-past")
    tab.sign_in(server.keys["maintain"])
    # Reschedule the late one from the list: it is no longer in the past.
    new_day = (now + timedelta(days=10)).date().isoformat()
    page.fill(f'[data-move="{ids["JBP-1"]}"]', new_day)
    page.click(f'button[data-reschedule="{ids["JBP-1"]}"]')
    assert toast(page, "Job moved to")
    page.wait_for_selector(f'li[data-job-id="{ids["JBP-1"]}"][data-past="0"]')
    assert server.get(f"/api/v1/jobs/{ids['JBP-1']}")["planned_for"].startswith(new_day)
    # Complete the other one from the list.
    page.click(f'button[data-complete="{ids["JBP-2"]}"]')
    form = f'form[data-complete-form="{ids["JBP-2"]}"]'
    page.fill(f"{form} [name=shim]", "-0.004")
    page.click(f"{form} button[type=submit]")
    assert toast(page, "Job done") == "Job done: adjustment of -0.004 mm recorded."
    page.wait_for_function(
        f"!document.querySelector('#job-list li[data-job-id=\"{ids['JBP-2']}\"]')", timeout=10_000
    )
    assert server.get(f"/api/v1/jobs/{ids['JBP-2']}")["status"] == "done"
    # The finished job stays visible on its axis page, as history.
    tab.open("/heads/JBP-2/axes/A")
    done = page.locator(f'#jobs-history li[data-job-id="{ids["JBP-2"]}"]')
    assert done.get_attribute("data-status") == "done"
    assert "done" in done.inner_text() and done.locator("button").count() == 0
    assert tab.errors == []


def test_sources_page_lists_state_errors_and_gaps(tab, server):
    serial = "SRC-PAGE"
    make_head(server, serial, site="Sources-Site")
    body = {
        "kind": "mtconnect",
        "url": "http://127.0.0.1:9/",  # nothing listens on the discard port: unreachable
        "serial": serial,
        "axes": {"A": {"angle": "a_pos"}},
        "interval_s": 3600,
    }
    r = server.api("POST", "/api/v1/sources", "admin", json=body)
    assert r.status_code == 201, r.text
    source_id = r.json()["id"]
    page = tab.page
    tab.open("/sources")
    card = page.locator(f'article.source[data-source="{source_id}"]')
    assert card.count() == 1
    text = card.inner_text()
    assert "MTConnect" in text and "http://127.0.0.1:9/" in text
    assert card.locator(f'a[href="/heads/{serial}"]').count() == 1
    assert card.locator(".chip[data-state]").count() == 1
    assert re.search(r"\d+ sources?", page.inner_text("#counts"))
    # The header links to every page and to the API docs.
    links = page.eval_on_selector_all("nav.pages a", "l => l.map(a => a.getAttribute('href'))")
    assert links == ["/", "/alerts", "/jobs", "/sources", "/users", "/docs"]
    assert page.get_attribute('nav.pages a[href="/sources"]', "aria-current") == "page"
    assert tab.errors == []


def test_void_and_unvoid_a_reading_from_the_axis_page(tab, server):
    features = server.get("/dashboard/features.json")
    if not features.get("reading_void"):
        pytest.skip("this server has no void/unvoid for readings yet (v1.2)")
    serial = "VOID-1"
    make_head(server, serial, site="Void-Site")
    post_readings(server, serial, "A", [90, 60, 30, 10])
    readings = server.get(f"/api/v1/heads/{serial}/axes/A/backlash?limit=10")["items"]
    target = readings[0]
    page = tab.page
    tab.open(f"/heads/{serial}/axes/A")
    tab.sign_in(server.keys["maintain"])
    row = f'#readings tr[data-reading-id="{target["id"]}"]'
    page.click(f'{row} button[data-void="{target["id"]}"]')
    assert "Say why" in page.inner_text("#readings-msg")  # a reason is asked for first
    page.fill(f'[data-reason-for="{target["id"]}"]', "entered in degrees by mistake")
    page.click(f'{row} button[data-void="{target["id"]}"]')
    assert toast(page, "Reading voided")
    page.wait_for_selector(f"{row}.void")
    stored = server.get(f"/api/v1/heads/{serial}/axes/A/backlash?limit=10")["items"]
    assert next(m for m in stored if m["id"] == target["id"])["void"] is True
    # Struck out on the chart, not among the method markers (the chart is redrawn after the
    # table: wait for it rather than read it at once).
    page.wait_for_function(
        "(document.getElementById('trend').data || []).some(t => t.meta === 'void')",
        timeout=20_000,
    )
    page.click(f'{row} button[data-unvoid="{target["id"]}"]')
    assert toast(page, "Reading restored")
    page.wait_for_selector(f"{row}:not(.void)")
    stored = server.get(f"/api/v1/heads/{serial}/axes/A/backlash?limit=10")["items"]
    assert not next(m for m in stored if m["id"] == target["id"]).get("void")
    assert tab.errors == []


def test_empty_axis_future_reading_and_shim_below_one_step(tab, server):
    page = tab.page
    # An axis without readings: an explanation, no chart grid from January 2000.
    make_head(server, "EMPTY-1", site="Empty-Site")
    tab.open("/heads/EMPTY-1/axes/A")
    assert "No backlash reading yet" in page.inner_text("[data-testid=trend-empty]")
    assert page.locator("#trend .main-svg").count() == 0
    assert "no reading yet" in page.inner_text("#axis-sub")
    assert "–" not in page.inner_text("#axis-sub").split("·")[-1]
    assert page.locator("[data-testid=readings-empty]").count() == 1
    tab.open("/heads/EMPTY-1")
    assert page.locator("[data-testid=trend-empty]").count() == 2  # A and C
    assert page.locator(".axis-card .main-svg").count() == 0
    # A reading dated 20 h ahead is flagged where it is listed and in the header.
    make_head(server, "FUT-1", site="Future-Site")
    post_readings(server, "FUT-1", "A", [30, 20, 10, -20 / 24])
    tab.open("/heads/FUT-1/axes/A")
    assert page.locator("#readings [data-testid=future-reading]").count() == 1
    assert page.locator("#axis-sub [data-testid=future-reading]").count() == 1
    assert tab.errors == []


def test_shim_card_and_clamping_check_in_the_browser(tab, server):
    tab.open("/")
    page = tab.page
    got = page.evaluate(
        """async () => {
          const { t } = await import('/static/js/i18n.js');
          return [t('shim.below_step', { step: '0.010 mm' }),
                  t('shim.clamping_defaults', { fields: 'Rated torque' })];
        }"""
    )
    assert got[0].startswith("No change") and "0.010 mm" in got[0]
    assert "Rated torque" in got[1] and "default" in got[1]
    # Every demo axis rests on default torque and sleeve data: the card says so, not "✗".
    tab.open("/heads/DSH-0001/axes/A")
    clamping = page.inner_text("[data-testid=clamping]")
    shim = server.get("/api/v1/heads/DSH-0001/axes/A/shim")
    if not shim["clamping_ok"]:
        assert "✗" not in clamping and "default values" in clamping
    headline = page.inner_text("[data-testid=shim-headline]")
    if abs(shim["shim_change_mm"]) < shim["step_mm"]:
        assert headline.startswith("No change")
    assert tab.errors == []


def test_sign_in_resumes_the_click_and_forms_round_stored_numbers(tab, server):
    serial = "DRV-ROUND"
    make_head(server, serial, site="Round-Site")
    noisy = {"shim_thickness_mm": 2.0460000000000003}  # as a sum of floats leaves it
    r = server.api("PUT", f"/api/v1/heads/{serial}/axes/A/drive", "maintain", json=noisy)
    assert r.status_code == 200, r.text
    page = tab.page
    tab.open(f"/heads/{serial}")
    # Without a key the click asks for one; once given, the form opens: the click is not lost.
    page.click("[data-edit-drive=A]")
    page.wait_for_selector("dialog[open] #signin-key")
    page.fill("#signin-key", server.keys["maintain"])
    page.click("#signin-form button[type=submit]")
    page.wait_for_selector("#drive-form:not(.hidden) #drive-shim_thickness_mm")
    assert page.input_value("#drive-shim_thickness_mm") == "2.046"
    assert tab.errors == []


def test_fleet_timeline_labels_every_row_and_keeps_its_dates_above_the_scroll(tab, server):
    page = tab.page
    tab.open("/")
    rows = page.evaluate("document.getElementById('timeline').data[1].y")
    labels = page.eval_on_selector_all("#timeline .ytick text", "l => l.map(e => e.textContent)")
    assert sorted(labels) == sorted(rows)  # every row labelled (the DOM lists them bottom up)
    # The dates and the legend are a plot of their own outside the scrolling box.
    assert page.locator(".chart-scroll #timeline-axis").count() == 0
    assert page.locator("#timeline-axis .xtick").count() >= 3
    assert page.locator("#timeline-axis .legendtext").count() >= 2
    assert page.locator("#timeline .xtick text").count() == 0
    assert tab.errors == []


def _redrawn(page, selector: str) -> None:
    """Mark the element ``selector`` finds, ask the page to re-read (what a sign-in does) and wait
    until that element has been replaced by a new drawing of the list."""
    page.eval_on_selector(selector, "el => { el.dataset.old = '1'; }")
    page.evaluate("window.dispatchEvent(new CustomEvent('shimcast:key'))")
    page.wait_for_function(
        "s => { const el = document.querySelector(s); return el && el.dataset.old !== '1'; }",
        arg=selector,
        timeout=10_000,
    )


def test_a_redraw_keeps_what_was_typed_into_a_list(tab, server):
    """A sign-in or a live update re-draws the alert and job lists; a note being typed, a box
    ticked and a date picked survive it (they were wiped, and the click then sent the page's old
    value: a job 'moved' to the day it already had, an acknowledgement without its note)."""
    if not server.get("/dashboard/features.json").get("jobs"):
        pytest.skip("this server has no jobs API")
    site = "Keep-Site"
    for serial in ("KEEP-1", "KEEP-2"):
        make_head(server, serial, site=site)
        post_readings(server, serial, "A", [90, 60, 30, 10])
        post_readings_above_limit(server, serial, "A", 0.012)
    planned = (datetime.now(UTC) + timedelta(days=30)).isoformat()
    r = server.api(
        "POST", "/api/v1/heads/KEEP-1/axes/A/jobs", "maintain", json={"planned_for": planned}
    )
    assert r.status_code == 201, r.text
    job_id = r.json()["id"]
    page = tab.page

    tab.open(f"/alerts?site={site}")
    alert_id = page.get_attribute(
        "#alert-list li[data-alert-id][data-status=firing]", "data-alert-id"
    )
    note = f"#alert-list input[data-note-for='{alert_id}']"
    page.fill(note, "shim ordered")
    page.check(f"#alert-list input[data-pick='{alert_id}']")
    _redrawn(page, note)
    assert page.input_value(note) == "shim ordered"
    assert page.is_checked(f"#alert-list input[data-pick='{alert_id}']")
    # A field nobody touched is drawn afresh, not carried over.
    others = page.eval_on_selector_all(
        "#alert-list input.ack-note[data-note-for]", "l => l.map(i => i.value)"
    )
    assert sorted(others) == sorted(["shim ordered"] + [""] * (len(others) - 1))

    tab.open(f"/jobs?site={site}")
    move = f'[data-move="{job_id}"]'
    day = (datetime.now(UTC) + timedelta(days=12)).date().isoformat()
    page.fill(move, day)
    _redrawn(page, move)
    assert page.input_value(move) == day
    assert tab.errors == []


def test_a_list_answer_overtaken_by_a_later_one_is_not_drawn(tab):
    """The /alerts and /jobs lists re-read through ``api.newestOnly``: when an earlier read
    (a sign-in's) comes back after a later one (a write's), the earlier answer is dropped."""
    tab.open("/jobs")
    got = tab.page.evaluate(
        """async () => {
          const { newestOnly } = await import("/static/js/api.js");
          const release = [];
          const load = (n) => new Promise((resolve) => release.push(() => resolve(n)));
          const read = newestOnly(load);
          const earlier = read(1);
          const later = read(2);
          release[1]();
          const second = await later;
          release[0]();
          return [await earlier, second];
        }"""
    )
    assert got == [None, {"value": 2}]
