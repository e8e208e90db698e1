"""Open jobs as an iCalendar feed (RFC 5545) that Outlook or Thunderbird subscribe to."""

from datetime import datetime, timedelta

from icalendar import Calendar, Event

from shimcast.core.units import ARCSEC_PER_DEG
from shimcast.web import dashboard_url

PRODID = "-//Shimcast//maintenance jobs//EN"


def _description(job: dict, url: str) -> str:
    rec = job["recommendation"]
    lines = [
        f"Shim now {rec['shim_now_mm']:.3f} mm -> new {rec['shim_new_mm']:.3f} mm "
        f"(change {rec['shim_change_mm']:+.3f} mm)",
        f"Backlash at planning {rec['backlash_deg']:.5f} deg "
        f"({rec['backlash_deg'] * ARCSEC_PER_DEG:.1f} arcsec)",
    ]
    if job["assignee"]:
        lines.append(f"Assignee: {job['assignee']}")
    if job["note"]:
        lines.append(f"Note: {job['note']}")
    lines.append(url)
    return "\n".join(lines)


def jobs_calendar(jobs: list[dict], base_url: str, duration: timedelta, now: datetime) -> bytes:
    """One VEVENT per job; UID and SEQUENCE let a subscribed client update moved jobs in place."""
    calendar = Calendar()
    calendar.add("prodid", PRODID)
    calendar.add("version", "2.0")
    calendar.add("x-wr-calname", "Shimcast maintenance jobs")
    for job in jobs:
        url = dashboard_url(base_url, job["serial"], job["axis"])
        event = Event.new(
            uid=f"job-{job['id']}@shimcast",
            stamp=now,
            start=job["planned_for"],
            end=job["planned_for"] + duration,
            summary=f"Shim adjustment {job['serial']} {job['axis']}",
            description=_description(job, url),
            location=job["site"] or None,
            sequence=job["sequence"],
            last_modified=job["updated_at"],
            created=job["created_at"],
            url=url,
        )
        calendar.add_component(event)
    return calendar.to_ical()
