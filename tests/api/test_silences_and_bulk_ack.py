"""Silences (axis or head, who and why, with an expiry) and acknowledging several alerts at once."""

from datetime import UTC, datetime, timedelta

import pytest
from alerts_helpers import alerts, exceed_limit
from sqlalchemy import func, select

from shimcast.alerts.models import AlertEvent, WebhookDelivery
from shimcast.config import Settings


@pytest.fixture
def settings(db_url) -> Settings:
    return Settings(
        database_url=db_url,
        public_read=False,
        alerts_refresh_enabled=False,
        alerts_worker_enabled=False,
    )


def later(days: float) -> str:
    return (datetime.now(UTC) + timedelta(days=days)).isoformat()


def silence(client, auth, **body) -> dict:
    response = client.post("/api/v1/silences", json=body, headers=auth["maintain"])
    assert response.status_code == 201, response.text
    return response.json()


def counts(session) -> tuple[int, int]:
    session.expire_all()
    events = session.scalar(select(func.count()).select_from(AlertEvent))
    deliveries = session.scalar(select(func.count()).select_from(WebhookDelivery))
    return events, deliveries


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
    assert alerts(client, auth["read"], axis="A", status="firing")  # still fires and shows
    events, deliveries = counts(session)
    assert events >= 1 and deliveries == 0

    exceed_limit(client, auth["ingest"], axis="C")  # the other axis is not silenced
    _, deliveries = counts(session)
    assert deliveries >= 1

    listed = client.get("/api/v1/silences", params={"active": True}, headers=auth["read"])
    assert [s["id"] for s in listed.json()["items"]] == [one["id"]]
    ended = client.delete(f"/api/v1/silences/{one['id']}", headers=auth["maintain"])
    assert ended.status_code == 200 and ended.json()["active"] is False
    assert ended.json()["ended_at"] is not None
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
