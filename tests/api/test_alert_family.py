"""One alert per axis for the adjustment family: planned → due → limit exceeded escalate one
alert in place (rule and severity follow), its wording, both units and the dashboard link."""

from datetime import UTC, datetime, timedelta

import pytest
from alerts_helpers import (
    LIMIT_DEG,
    adjust,
    alerts,
    exceed_limit,
    post_readings,
    quiet_settings,
    readings,
)
from sqlalchemy import func, select

from shimcast.alerts.models import AlertEvent
from shimcast.config import Settings
from shimcast.estimates.summary import EstimateSummary


@pytest.fixture
def settings(db_url) -> Settings:
    return quiet_settings(
        db_url,
        alerts_planned_lead_days=3650.0,
        alerts_due_lead_days=0.0,
        public_base_url="https://shimcast.plant.example",
    )


def family(client, auth) -> list[dict]:
    return [
        a
        for a in alerts(client, auth["read"])
        if a["rule"] in ("adjustment_planned", "adjustment_due", "limit_exceeded")
    ]


def test_one_overdue_axis_has_one_critical_alert(client, auth, head):
    exceed_limit(client, auth["ingest"])
    [alert] = family(client, auth)
    assert alert["rule"] == "limit_exceeded" and alert["severity"] == "critical"
    assert alert["status"] == "firing"
    assert "0.00650° (23.4″)" in alert["summary"] and "0.00500° (18.0″)" in alert["summary"]
    assert alert["details"]["limit_arcsec"] == pytest.approx(18.0)
    assert alert["details"]["backlash_arcsec"] == pytest.approx(
        alert["details"]["backlash_deg"] * 3600
    )


def test_the_family_escalates_in_place_and_resolves_once(app, client, auth, head, session):
    end = datetime.now(UTC) - timedelta(days=1)
    growing = [0.0010 + 0.00008 * i for i in range(20)]
    post_readings(client, auth["ingest"], readings(growing, end=end))
    [planned] = family(client, auth)
    assert planned["rule"] == "adjustment_planned" and planned["severity"] == "minor"
    assert "plan an adjustment; 10 % chance it is due in" in planned["summary"]

    app.state.settings.alerts_due_lead_days = 3650.0  # now the P50 is "close" as well
    post_readings(client, auth["ingest"], readings([0.0026], end=end + timedelta(hours=6)))
    [due] = family(client, auth)
    assert due["id"] == planned["id"]
    assert (due["rule"], due["severity"]) == ("adjustment_due", "major")
    assert due["details"]["escalated_from"] == "adjustment_planned"

    ack = client.post(f"/api/v1/alerts/{due['id']}/ack", json={}, headers=auth["maintain"])
    assert ack.json()["status"] == "acknowledged"
    post_readings(client, auth["ingest"], readings([1.3 * LIMIT_DEG] * 6, every_days=0.05))
    [limit] = family(client, auth)
    assert limit["id"] == planned["id"]
    assert (limit["rule"], limit["severity"], limit["status"]) == (
        "limit_exceeded",
        "critical",
        "firing",  # a worse condition needs attention again, acknowledged or not
    )
    assert limit["details"]["escalated_from"] == "adjustment_due"

    events = session.scalars(
        select(AlertEvent).where(AlertEvent.alert_id == planned["id"]).order_by(AlertEvent.id)
    ).all()
    assert [(e.type, e.payload["alert"]["severity"]) for e in events] == [
        ("alert.firing", "minor"),
        ("alert.firing", "major"),
        ("alert.acknowledged", "major"),
        ("alert.firing", "critical"),
    ]
    link = events[-1].payload["links"]["dashboard"]
    assert link == "https://shimcast.plant.example/heads/DSH-0001/axes/A"

    # An adjustment answers the alert (as a completed job does): it resolves, and the
    # condition that still holds after the work (the due date "close" by these wide settings)
    # fires a new one.
    adjust(client, auth["maintain"], after_deg=0.0005)
    answered = client.get(f"/api/v1/alerts/{planned['id']}", headers=auth["read"]).json()
    assert answered["status"] == "resolved"
    assert answered["details"]["resolution"].startswith("answered by the adjustment of ")
    [again] = [a for a in family(client, auth) if a["status"] != "resolved"]
    assert again["id"] != planned["id"] and again["rule"] == "adjustment_due"

    # Urgency falling without work (the due lead shortened): lowered in place, no notification.
    def events_of(alert_id):
        return session.scalar(
            select(func.count()).select_from(AlertEvent).where(AlertEvent.alert_id == alert_id)
        )

    n_events = events_of(again["id"])
    app.state.settings.alerts_due_lead_days = 0.0
    post_readings(client, auth["ingest"], readings([0.0006]))
    lower = client.get(f"/api/v1/alerts/{again['id']}", headers=auth["read"]).json()
    assert (lower["rule"], lower["severity"], lower["status"]) == (
        "adjustment_planned",
        "minor",
        "firing",
    )
    assert events_of(again["id"]) == n_events
    # No family condition left: the one alert resolves, once.
    app.state.settings.alerts_planned_lead_days = 0.0
    post_readings(client, auth["ingest"], readings([0.0006]))
    resolved = client.get(f"/api/v1/alerts/{again['id']}", headers=auth["read"]).json()
    assert resolved["status"] == "resolved"
    assert events_of(again["id"]) == n_events + 1
    assert [a["status"] for a in family(client, auth)] == ["resolved", "resolved"]


def test_due_now_says_now(client, auth, head):
    exceed_limit(client, auth["ingest"])
    from shimcast.alerts import rules

    now = datetime.now(UTC)
    facts = rules.AxisFacts(
        label="X A", limit_deg=LIMIT_DEG, summary=EstimateSummary(due_p10=now, due_p50=now)
    )
    due = rules.adjustment_due(facts, 14.0, now + timedelta(hours=3))
    assert "adjustment due now (P50" in due.summary and "0.0 days" not in due.summary
    planned = rules.adjustment_planned(facts, 30.0, now)
    assert "10 % chance it is due now" in planned.summary
    soon = rules.adjustment_due(
        rules.AxisFacts(
            label="X A",
            limit_deg=LIMIT_DEG,
            summary=EstimateSummary(due_p50=now + timedelta(days=3)),
        ),
        14.0,
        now,
    )
    assert "adjustment due in 3.0 days" in soon.summary
