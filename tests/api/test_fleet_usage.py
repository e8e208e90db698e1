"""POST /api/v1/usage: usage days of many axes in one batch give the estimates, open alerts and
alert events that posting them one axis at a time gives; a bad day stores nothing; an axis that
stays on the calendar clock keeps the state a replay would give, without the replay."""

from datetime import UTC, datetime, timedelta

import pytest
from sqlalchemy import func, select
from test_fleet_backlash import _events, _history, _last_event_id, _make_fleet, _state

from shimcast.estimates import adapters
from shimcast.estimates import service as estimates_service
from shimcast.estimates.models import AxisEstimate
from shimcast.fleet.service import get_axis
from shimcast.usage.models import AxisUsageDay

TODAY = datetime.now(UTC).date()
N_USAGE_DAYS = 14


def _usage_day(k: int, name: str, offset: int) -> dict:
    """Head ``k``'s axis ``name`` on the day ``offset`` days before today: heads 1 and 2 run
    one and three shifts with a weekend stop; head 0 posts travel only (no running hours)."""
    on = TODAY - timedelta(days=offset)
    shift = 8.0 if k == 1 else 22.0
    weekend = on.weekday() >= 5
    out: dict = {"date": on.isoformat()}
    if k > 0:
        out["running_h"] = 0.0 if weekend else shift - (0.5 if name == "C" else 0.0)
        out["reversals"] = 300 * (k + 1)
    out["travel_deg"] = 1000.0 * (k + 1) + (0.0 if weekend else 40_000.0) + offset
    return out


def _usage_posts(k: int) -> list[list[int]]:
    """Day offsets posted together: head 0 only its last five days (it stays on the calendar);
    heads 1 and 2 their first week in one post (the clock starts with its seventh day), then
    a day at a time, and the last day twice (replaced, with other figures)."""
    if k == 0:
        return [[5, 4, 3], [2], [1]]
    first = list(range(N_USAGE_DAYS, N_USAGE_DAYS - 7, -1))
    return [first, *[[o] for o in range(N_USAGE_DAYS - 7, 0, -1)], [1]]


def _campaign(history, now: datetime) -> dict[tuple[int, str], dict]:
    """A reading an axis two hours before ``now``, a little above its last one."""
    return {
        key: {
            **rows[-1],
            "measured_at": (now - timedelta(hours=2)).isoformat(),
            "backlash_deg": round(rows[-1]["backlash_deg"] + 3e-5, 7),
            "key": "campaign",
        }
        for key, rows in history.items()
    }


def _post_history(client, auth, serials, history) -> None:
    rows = [
        {**row, "serial": serials[k], "axis": name}
        for (k, name), axis_rows in history.items()
        for row in axis_rows
    ]
    response = client.post("/api/v1/backlash", json={"measurements": rows}, headers=auth["ingest"])
    assert response.status_code == 201, response.text


def test_fleet_usage_gives_the_per_axis_estimates_alerts_and_events(
    client, auth, session, monkeypatch
):
    frozen = datetime.now(UTC).replace(microsecond=0)
    monkeypatch.setattr(estimates_service, "utcnow", lambda: frozen)
    one = _make_fleet(client, "ONE")
    batch = _make_fleet(client, "BAT")
    history = _history(frozen - timedelta(days=7 * 30 + 3))
    _post_history(client, auth, one, history)
    _post_history(client, auth, batch, history)
    # A plan around the clock, where the axes ran one or three shifts: their due dates on a
    # usage clock come through it, weeks earlier than their readings alone say.
    plan = {"hours_by_weekday": [24] * 7}
    assert client.put("/api/v1/sites/Brno/calendar", json=plan, headers=auth["maintain"]).is_success

    one_mark = _last_event_id(session)
    posts = {k: _usage_posts(k) for k in range(3)}
    answers_one = []
    for step in range(max(len(p) for p in posts.values())):
        for k in range(3):
            if step >= len(posts[k]):
                continue
            for name in "AC":
                days = [_usage_day(k, name, o) for o in posts[k][step]]
                if step == len(posts[k]) - 1 and k > 0:
                    days = [{**d, "travel_deg": d["travel_deg"] + 5.0} for d in days]
                response = client.post(
                    f"/api/v1/heads/{one[k]}/axes/{name}/usage",
                    json={"days": days},
                    headers=auth["ingest"],
                )
                assert response.status_code == 201, response.text
                answers_one.append(response.json())
    # Then the next campaign's readings, on the clocks the usage gave: one request an axis ...
    for (k, name), reading in _campaign(history, frozen).items():
        response = client.post(
            f"/api/v1/heads/{one[k]}/axes/{name}/backlash",
            json={"measurements": [reading]},
            headers=auth["ingest"],
        )
        assert response.status_code == 201, response.text
    one_until = _last_event_id(session)

    batch_mark = one_until
    replaced_flags = []
    for step in range(max(len(p) for p in posts.values())):
        days = []
        for k in range(3):
            if step >= len(posts[k]):
                continue
            for name in "AC":
                for o in posts[k][step]:
                    d = _usage_day(k, name, o)
                    if step == len(posts[k]) - 1 and k > 0:
                        d["travel_deg"] += 5.0
                    days.append({**d, "serial": batch[k], "axis": name})
        response = client.post("/api/v1/usage", json={"days": days}, headers=auth["ingest"])
        assert response.status_code == 201, response.text
        body = response.json()
        assert body["accepted"] == len(days)
        assert body["replaced"] == len(body["replaced_days"])
        replaced_flags += [i in body["replaced_days"] for i in range(len(days))]
    # ... and one batch for the fleet (the usage clocks of its axes read together).
    rows = [
        {**r, "serial": batch[k], "axis": n} for (k, n), r in _campaign(history, frozen).items()
    ]
    response = client.post("/api/v1/backlash", json={"measurements": rows}, headers=auth["ingest"])
    assert response.status_code == 201, response.text
    batch_until = _last_event_id(session)
    # The same days replaced: the last day of heads 1 and 2, posted twice.
    assert sum(a["replaced"] for a in answers_one) == sum(replaced_flags) == 4

    clocks = set()
    alerts, events = [], []
    for k in range(3):
        for name in "AC":
            state = _state(session, one[k], name)
            assert state == _state(session, batch[k], name), (k, name)
            clocks.add(state["summary"]["wear_clock"])
            alerts += state["alerts"]
            written = _events(session, one[k], name, one_mark, one_until)
            assert written == _events(session, batch[k], name, batch_mark, batch_until), (k, name)
            events += written
    assert clocks == {"running_h", "calendar"}, "axes on a usage clock and on the calendar"
    assert alerts, "the fast-wearing head should have an open alert"
    assert events, "the usage should move an alert"


@pytest.mark.parametrize(
    ("row", "loc", "words"),
    [
        ({"serial": "NOPE-1"}, ["body", "days", 1, "serial"], "no head"),
        ({"axis": "B"}, ["body", "days", 1, "axis"], "no axis"),
        ({"running_h": 25.0}, ["body", "days", 1, "running_h"], "24"),
        ({"travel_deg": -1.0}, ["body", "days", 1, "travel_deg"], "0"),
        ({"date": (TODAY + timedelta(days=3)).isoformat()}, ["body", "days", 1, "date"], "future"),
    ],
)
def test_a_bad_day_is_a_422_naming_it_and_nothing_is_stored(
    client, auth, head, session, row, loc, words
):
    good = {"serial": "DSH-0001", "axis": "A", "date": (TODAY - timedelta(days=2)).isoformat()}
    second = {**good, "date": (TODAY - timedelta(days=1)).isoformat(), "running_h": 4.0, **row}
    body = {"days": [{**good, "running_h": 8.0}, second]}
    response = client.post("/api/v1/usage", json=body, headers=auth["ingest"])
    assert response.status_code == 422, response.text
    items = response.json()["detail"]
    assert any(item["loc"][: len(loc)] == loc and words in item["msg"] for item in items), items
    assert session.scalar(select(func.count(AxisUsageDay.id))) == 0


def test_fleet_usage_needs_the_ingest_scope_a_day_once_and_replays_its_key(client, auth, head):
    on = (TODAY - timedelta(days=1)).isoformat()
    row = {"serial": "DSH-0001", "axis": "A", "date": on, "running_h": 8.0}
    assert client.post("/api/v1/usage", json={"days": [row]}).status_code == 401
    read = client.post("/api/v1/usage", json={"days": [row]}, headers=auth["read"])
    assert read.status_code == 403
    twice = client.post("/api/v1/usage", json={"days": [row, row]}, headers=auth["ingest"])
    assert twice.status_code == 422 and "twice" in twice.text
    assert (
        client.post("/api/v1/usage", json={"days": []}, headers=auth["ingest"]).status_code == 422
    )
    # Another axis may have the same date in the batch.
    other = {**row, "axis": "C"}
    headers = {**auth["ingest"], "Idempotency-Key": "nightly-1"}
    first = client.post("/api/v1/usage", json={"days": [row, other]}, headers=headers)
    assert first.status_code == 201, first.text
    assert first.json() == {"accepted": 2, "replaced": 0, "replaced_days": []}
    again = client.post("/api/v1/usage", json={"days": [row, other]}, headers=headers)
    assert again.headers["Idempotent-Replayed"] == "true"
    assert again.json() == first.json()
    fresh = client.post(
        "/api/v1/usage",
        json={"days": [{**other, "running_h": 9.0}, {**row, "date": TODAY.isoformat()}]},
        headers=auth["ingest"],
    )
    assert fresh.json() == {"accepted": 2, "replaced": 1, "replaced_days": [0]}


def _seed_readings(client, auth, serial="DSH-0001") -> None:
    start = datetime.now(UTC) - timedelta(days=200)
    rows = [
        {
            "measured_at": (start + timedelta(days=7 * w)).isoformat(),
            "backlash_deg": 0.0012 + 4e-5 * w + (3e-5 if w % 3 else -2e-5),
            "method": ("laser_interferometer", "ballbar")[w % 2],
            "key": f"w{w}",
        }
        for w in range(28)
    ]
    for name in "AC":
        response = client.post(
            f"/api/v1/heads/{serial}/axes/{name}/backlash",
            json={"measurements": rows},
            headers=auth["ingest"],
        )
        assert response.status_code == 201, response.text


def _row(session, name="A") -> AxisEstimate:
    row = session.get(AxisEstimate, get_axis(session, "DSH-0001", name).id)
    session.refresh(row)
    return row


def test_an_axis_left_on_the_calendar_is_not_replayed_and_keeps_the_replayed_state(
    client, auth, head, session, monkeypatch
):
    """Fewer usage days than a usage clock needs: the post does not replay the axis (the
    replay's own function is not called), and the state it keeps is the one a replay from the
    first reading gives; the seventh day puts the axis on a usage clock, which is replayed."""
    frozen = datetime.now(UTC).replace(microsecond=0)
    monkeypatch.setattr(estimates_service, "utcnow", lambda: frozen)  # one "now" for summaries
    _seed_readings(client, auth)
    replays = []
    original = estimates_service.estimation.reading_verdicts

    def counted(readings, *args, **kwargs):
        replays.append(len(readings))
        return original(readings, *args, **kwargs)

    monkeypatch.setattr(estimates_service.estimation, "reading_verdicts", counted)
    base = "/api/v1/heads/DSH-0001/axes/A/usage"
    for offset in range(8, 2, -1):  # six days: still the calendar
        day = {"date": (TODAY - timedelta(days=offset)).isoformat(), "running_h": 8.0}
        assert client.post(base, json={"days": [day]}, headers=auth["ingest"]).status_code == 201
    assert replays == []
    row = _row(session)
    kept = (row.filter_state, row.n_readings, row.last_measured_at, row.due_p50)
    assert adapters.WEAR_CLOCK_KEY not in row.filter_state
    # What a replay from the first reading (with the prior the state began from) stores.
    axis = get_axis(session, "DSH-0001", "A")
    params = adapters.replay_params(session, axis, row)
    estimates_service.rerun_axis(session, axis, params)
    replayed = (row.filter_state, row.n_readings, row.last_measured_at, row.due_p50)
    session.rollback()
    assert replays == [28]
    assert kept == replayed

    replays.clear()
    day = {"date": (TODAY - timedelta(days=2)).isoformat(), "running_h": 16.0}
    assert client.post(base, json={"days": [day]}, headers=auth["ingest"]).status_code == 201
    assert replays == [28], "the seventh day starts the usage clock: the axis is replayed"
    row = _row(session)
    assert row.filter_state[adapters.WEAR_CLOCK_KEY] == "running_h"
    assert row.filter_state != kept[0]
