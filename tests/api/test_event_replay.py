"""SSE ids and Last-Event-ID: a client reconnecting gets what it missed from the table."""

import json

import httpx
from alerts_helpers import LIMIT_DEG, ServerThread, readings


def read_events(stream) -> list[tuple[int, dict]]:
    """Events (id, data) before the ': connected' comment."""
    events, event_id = [], None
    for line in stream.iter_lines():
        if line.startswith(": connected"):
            return events
        if line.startswith("id:"):
            event_id = int(line[3:].strip())
        elif line.startswith("data:"):
            events.append((event_id, json.loads(line[5:].strip())))
    return events


def test_last_event_id_replays_what_was_missed(app, auth):
    with ServerThread(app) as server, httpx.Client(base_url=server.url, timeout=10) as http:
        http.post("/api/v1/heads", json={"serial": "DSH-0001"}, headers=auth["admin"])
        # Three events: one alert per axis (the adjustment family is one alert), then an ack.
        for axis in ("A", "C"):
            response = http.post(
                f"/api/v1/heads/DSH-0001/axes/{axis}/backlash",
                json=readings([1.3 * LIMIT_DEG] * 20),
                headers=auth["ingest"],
            )
            assert response.status_code == 201
        firing = http.get("/api/v1/alerts", params={"axis": "A"}, headers=auth["read"]).json()
        assert firing["total"] == 1
        alert_id = firing["items"][0]["id"]
        ack = http.post(f"/api/v1/alerts/{alert_id}/ack", json={}, headers=auth["maintain"])
        assert ack.status_code == 200
        headers = {**auth["read"], "Last-Event-ID": "0"}
        with http.stream("GET", "/api/v1/events", headers=headers) as stream:
            missed = read_events(stream)
        assert len(missed) == 3
        ids = [event_id for event_id, _ in missed]
        assert ids == sorted(ids) and len(set(ids)) == 3
        assert [m["type"] for _, m in missed] == [
            "alert.firing",
            "alert.firing",
            "alert.acknowledged",
        ]
        headers["Last-Event-ID"] = str(ids[1])
        with http.stream("GET", "/api/v1/events", headers=headers) as stream:
            assert [event_id for event_id, _ in read_events(stream)] == [ids[2]]
        # Without the header nothing is replayed; a nonsense header is ignored.
        for extra in ({}, {"Last-Event-ID": "not-a-number"}):
            with http.stream("GET", "/api/v1/events", headers={**auth["read"], **extra}) as s:
                assert read_events(s) == []
