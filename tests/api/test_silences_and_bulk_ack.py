"""Silences (axis or head, who and why, with an expiry) and acknowledging several alerts at once."""

from datetime import UTC, datetime, timedelta

import pytest
from alerts_helpers import (
    LIMIT_DEG,
    adjust,
    alerts,
    by_rule,
    deliveries,
    exceed_limit,
    quiet_settings,
)
from sqlalchemy import func, select

from shimcast.alerts.delivery import Outcome, claim_due, record
from shimcast.alerts.models import AlertEvent, AlertSilence, WebhookDelivery
from shimcast.config import Settings
from shimcast.database import utcnow
from shimcast.fleet.models import Head


@pytest.fixture
def settings(db_url) -> Settings:
    return quiet_settings(db_url)


def later(days: float) -> str:
    return (datetime.now(UTC) + timedelta(days=days)).isoformat()


def silence(client, auth, **body) -> dict:
    response = client.post("/api/v1/silences", json=body, headers=auth["maintain"])
    assert response.status_code == 201, response.text
    return response.json()


def counts(session, status: str = "pending") -> tuple[int, int]:
    """Events, and deliveries in ``status``."""
    session.expire_all()
    events = session.scalar(select(func.count()).select_from(AlertEvent))
    rows = session.scalar(
        select(func.count()).select_from(WebhookDelivery).where(WebhookDelivery.status == status)
    )
    return events, rows


def test_a_silence_keeps_the_outbox_quiet_but_hides_nothing(client, auth, head, session):
    client.post(
        "/api/v1/webhooks", json={"url": "https://hooks.example.com/a"}, headers=auth["admin"]
    )
    one = silence(
        client,
        auth,
        serial="DSH-0001",
        axis="A",
        expires_at=later(2),
        reason="spindle rebuild, readings unreliable",
    )
    assert one["active"] is True and one["created_by"] == "test-maintain"
    assert one["axis"] == "A" and one["reason"].startswith("spindle")

    exceed_limit(client, auth["ingest"], axis="A")
    [shown] = alerts(client, auth["read"], axis="A", status="firing")  # still fires and shows
    assert shown["silenced"] is True and shown["silence_id"] == one["id"]
    events, pending = counts(session)
    assert events >= 1 and pending == 0
    # Not silently dropped: the delivery log says it was not sent, and which silence kept it.
    _, kept = counts(session, "silenced")
    assert kept == events
    row = session.scalars(select(WebhookDelivery)).first()
    assert row.silence_id == one["id"] and row.silenced_at is not None and row.attempts == 0

    exceed_limit(client, auth["ingest"], axis="C")  # the other axis is not silenced
    _, pending = counts(session)
    assert pending >= 1
    [other] = alerts(client, auth["read"], axis="C", status="firing")
    assert other["silenced"] is False and other["silence_id"] is None

    listed = client.get("/api/v1/silences", params={"active": True}, headers=auth["read"])
    assert [s["id"] for s in listed.json()["items"]] == [one["id"]]
    assert listed.json()["items"][0]["silenced_deliveries"] == kept
    ended = client.delete(f"/api/v1/silences/{one['id']}", headers=auth["maintain"])
    assert ended.status_code == 200 and ended.json()["active"] is False
    assert ended.json()["ended_at"] is not None
    assert alerts(client, auth["read"], axis="A", status="firing")[0]["silenced"] is False
    assert (
        client.get("/api/v1/silences", params={"active": True}, headers=auth["read"]).json()[
            "total"
        ]
        == 0
    )
    assert (
        client.get("/api/v1/silences", params={"active": False}, headers=auth["read"]).json()[
            "total"
        ]
        == 1
    )


def test_a_head_silence_covers_both_axes(client, auth, head, session):
    client.post(
        "/api/v1/webhooks", json={"url": "https://hooks.example.com/a"}, headers=auth["admin"]
    )
    silence(client, auth, serial="DSH-0001", expires_at=later(1), reason="machine moved")
    exceed_limit(client, auth["ingest"], axis="A")
    exceed_limit(client, auth["ingest"], axis="C")
    assert counts(session)[1] == 0
    assert all(a["silenced"] for a in alerts(client, auth["read"]))


def test_a_new_silence_cancels_queued_deliveries_in_the_log(client, auth, head, session):
    hook = client.post(
        "/api/v1/webhooks", json={"url": "https://hooks.example.com/a"}, headers=auth["admin"]
    ).json()
    exceed_limit(client, auth["ingest"], axis="A")
    exceed_limit(client, auth["ingest"], axis="C")
    queued_a = [d for d in deliveries(client, auth, hook["id"]) if d["status"] == "pending"]
    assert queued_a  # the worker is off: still queued
    made = silence(client, auth, serial="DSH-0001", axis="A", expires_at=later(1), reason="rebuild")
    log = deliveries(client, auth, hook["id"])
    by_axis = {}
    for d in log:
        axis = client.get(f"/api/v1/alerts/{d['alert_id']}", headers=auth["read"]).json()["axis"]
        by_axis.setdefault(axis, []).append(d)
    assert {d["status"] for d in by_axis["A"]} == {"silenced"}
    assert {d["silence_id"] for d in by_axis["A"]} == {made["id"]}
    assert all(d["silenced_at"] and d["next_attempt_at"] is None for d in by_axis["A"])
    assert {d["status"] for d in by_axis["C"]} == {"pending"}  # the other axis still goes
    assert made["silenced_deliveries"] == len(by_axis["A"])
    only = client.get(
        f"/api/v1/webhooks/{hook['id']}/deliveries",
        params={"status": "silenced"},
        headers=auth["admin"],
    ).json()
    assert only["total"] == len(by_axis["A"])


def test_a_worker_skips_what_a_silence_covers_when_it_claims(app, client, auth, head, session):
    """A silence committed beside an event being written (neither saw the other) is still
    honoured: the worker marks the delivery silenced instead of sending it."""
    client.post(
        "/api/v1/webhooks", json={"url": "https://hooks.example.com/a"}, headers=auth["admin"]
    )
    exceed_limit(client, auth["ingest"], axis="A")
    exceed_limit(client, auth["ingest"], axis="C")
    head_id = session.scalar(select(Head.id).where(Head.serial == "DSH-0001"))
    racing = AlertSilence(
        head_id=head_id,
        axis="A",
        reason="made on another replica",
        created_by="test",
        created_at=utcnow(),
        expires_at=utcnow() + timedelta(hours=1),
    )
    session.add(racing)  # straight into the table: silence_queued did not run
    session.commit()
    claimed, _ = claim_due(app.state.sessionmaker, 100, 30.0)
    assert claimed
    session.expire_all()
    rows = session.scalars(select(WebhookDelivery).order_by(WebhookDelivery.id)).all()
    claimed_ids = {c.delivery_id for c in claimed}
    silenced = [r for r in rows if r.status == "silenced"]
    assert silenced and all(r.silence_id == racing.id for r in silenced)
    assert not claimed_ids & {r.id for r in silenced}
    # A batch in flight when a silence lands: a failure is not retried under it, a success
    # is recorded as what it was.
    made = silence(client, auth, serial="DSH-0001", expires_at=later(1), reason="all of it")
    assert made["silenced_deliveries"] == len(claimed)  # the leased ones were still pending
    now = utcnow()
    outcomes = [
        Outcome(c, now, 503 if i == 0 else 204, 1.0, "HTTP 503" if i == 0 else None)
        for i, c in enumerate(claimed)
    ]
    record(app.state.sessionmaker, outcomes, app.state.settings)
    session.expire_all()
    states = {
        r.id: r.status
        for r in session.scalars(select(WebhookDelivery).where(WebhookDelivery.id.in_(claimed_ids)))
    }
    assert states[claimed[0].delivery_id] == "silenced"
    assert all(states[c.delivery_id] == "delivered" for c in claimed[1:])


def test_an_adjustment_without_a_job_answers_the_family_alert(client, auth, head):
    exceed_limit(client, auth["ingest"])
    [limit] = by_rule(alerts(client, auth["read"]))["limit_exceeded"]
    client.post(f"/api/v1/alerts/{limit['id']}/ack", json={}, headers=auth["maintain"])
    # The work did not bring it under the limit: the acknowledged alert is answered and a new
    # one fires for what still holds, as after a completed job.
    adjust(client, auth["maintain"], after_deg=1.2 * LIMIT_DEG)
    old = client.get(f"/api/v1/alerts/{limit['id']}", headers=auth["read"]).json()
    assert old["status"] == "resolved"
    assert old["details"]["resolution"].startswith("answered by the adjustment of ")
    fresh = [a for a in alerts(client, auth["read"], status="firing") if a["id"] != limit["id"]]
    assert [a["rule"] for a in fresh] == ["limit_exceeded"]


def test_silence_input_is_checked(client, auth, head):
    cases = [
        ({"serial": "NOPE", "expires_at": later(1), "reason": "x"}, ["body", "serial"]),
        ({"serial": "DSH-0001", "expires_at": later(-1), "reason": "x"}, ["body", "expires_at"]),
        ({"serial": "DSH-0001", "expires_at": later(1), "reason": ""}, ["body", "reason"]),
        ({"serial": "DSH-0001", "expires_at": later(1)}, ["body", "reason"]),
        (
            {"serial": "DSH-0001", "axis": "B", "expires_at": later(1), "reason": "x"},
            ["body", "axis"],
        ),
    ]
    for body, loc in cases:
        response = client.post("/api/v1/silences", json=body, headers=auth["maintain"])
        assert response.status_code == 422, body
        assert response.json()["detail"][0]["loc"] == loc, body
    body = {"serial": "DSH-0001", "expires_at": later(1), "reason": "x"}
    assert client.post("/api/v1/silences", json=body, headers=auth["read"]).status_code == 403
    assert client.delete("/api/v1/silences/999", headers=auth["maintain"]).status_code == 404


def test_bulk_ack(client, auth, head):
    exceed_limit(client, auth["ingest"], axis="A")
    exceed_limit(client, auth["ingest"], axis="C")
    firing = [a["id"] for a in alerts(client, auth["read"], status="firing")]
    assert len(firing) >= 2
    first = client.post(f"/api/v1/alerts/{firing[0]}/ack", json={}, headers=auth["maintain"])
    assert first.status_code == 200
    response = client.post(
        "/api/v1/alerts/ack",
        json={"ids": firing, "note": "seen, job planned"},
        headers=auth["maintain"],
    )
    assert response.status_code == 200, response.text
    body = response.json()
    assert body["acknowledged"] == firing[1:] and body["unchanged"] == [firing[0]]
    assert {a["status"] for a in body["items"]} == {"acknowledged"}
    assert body["items"][1]["ack_note"] == "seen, job planned"
    assert alerts(client, auth["read"], status="firing") == []

    bad = client.post(
        "/api/v1/alerts/ack", json={"ids": [firing[0], 999999]}, headers=auth["maintain"]
    )
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "ids", 1]
    assert (
        client.post("/api/v1/alerts/ack", json={"ids": []}, headers=auth["maintain"]).status_code
        == 422
    )
    assert (
        client.post("/api/v1/alerts/ack", json={"ids": firing}, headers=auth["read"]).status_code
        == 403
    )
