"""Inputs found by review that used to answer 500 or store nonsense: each is now a 4xx naming
the field, and nothing of it is stored."""

import threading
from datetime import UTC, datetime, timedelta

import pytest

from shimcast.fleet.service import get_axis
from shimcast.measurements.schemas import BacklashIn
from shimcast.pipeline import add_backlash

BASE = "/api/v1/heads/DSH-0001/axes/A"
NOW = datetime.now(UTC).replace(microsecond=0)
HUGE = "1" + "0" * 400  # an integer no double can hold


def raw_post(client, url, text, headers):
    return client.post(url, content=text, headers={**headers, "Content-Type": "application/json"})


def first_loc(response) -> list:
    return response.json()["detail"][0]["loc"]


def test_racing_retries_with_one_key_store_it_once(app, head, db_url):
    if db_url.startswith("sqlite"):
        pytest.skip("SQLite runs one writer at a time; the race needs PostgreSQL")
    n = 8
    barrier = threading.Barrier(n)
    results, errors = [], []

    def retry() -> None:
        try:
            with app.state.sessionmaker() as session:
                axis = get_axis(session, "DSH-0001", "A")
                row = BacklashIn(
                    measured_at=NOW - timedelta(hours=1),
                    backlash_deg=0.002,
                    method="ballbar",
                    key="gw-1",
                )
                barrier.wait()
                results.append(add_backlash(session, axis, [row]))
        except Exception as error:  # noqa: BLE001 - reported by the assertion
            errors.append(error)

    threads = [threading.Thread(target=retry) for _ in range(n)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    assert sorted((r.accepted, r.duplicates) for r in results) == [(0, 1)] * (n - 1) + [(1, 0)]


def test_numbers_beyond_a_double(client, auth, head):
    t0 = NOW.timestamp() - 60
    body = f'{{"t": [{t0}], "current_a": [{HUGE}]}}'
    response = raw_post(client, f"{BASE}/current", body, auth["ingest"])
    assert response.status_code == 422 and first_loc(response) == ["body", "current_a", 0]
    body = f'{{"t": [{HUGE}], "current_a": [1.0]}}'
    response = raw_post(client, f"{BASE}/current", body, auth["ingest"])
    assert response.status_code == 422 and first_loc(response) == ["body", "t", 0]


@pytest.mark.parametrize(
    "when",
    ["0001-01-01T00:00:00+01:00", "1999-12-31T23:00:00Z", 1_780_000_000, "1780000000"],
)
def test_times_outside_the_monitored_range_or_not_iso(client, auth, head, when):
    row = {"measured_at": when, "backlash_deg": 0.002, "method": "ballbar"}
    response = client.post(f"{BASE}/backlash", json={"measurements": [row]}, headers=auth["ingest"])
    assert response.status_code == 422, response.text
    assert first_loc(response) == ["body", "measurements", 0, "measured_at"]
    window = client.get(f"{BASE}/backlash?since=0001-01-01T00:00:00%2B01:00", headers=auth["read"])
    assert window.status_code == 422 and first_loc(window) == ["query", "since"]


def test_iso230_readings_are_made_by_the_server_only(client, auth, head):
    row = {"measured_at": NOW.isoformat(), "backlash_deg": 0.002, "method": "iso230_2"}
    response = client.post(f"{BASE}/backlash", json={"measurements": [row]}, headers=auth["ingest"])
    assert response.status_code == 422
    assert first_loc(response) == ["body", "measurements", 0, "method"]


def test_positioning_deviations_out_of_range(client, auth, head):
    run = {
        "measured_at": NOW.isoformat(),
        "targets_deg": [0, 10],
        "forward": [[1e308, 1e308], [0, 0]],
        "backward": [[0, 0], [0, 0]],
    }
    response = client.post(f"{BASE}/positioning", json=run, headers=auth["ingest"])
    assert response.status_code == 422 and first_loc(response)[:2] == ["body", "forward"]
    assert client.get(f"{BASE}/backlash", headers=auth["read"]).json()["total"] == 0


def test_positioning_csv_that_parses_but_breaks_the_limits(client, auth, head):
    one_run_each = "0,1,up,0.001\n10,1,up,0.002\n0,1,down,0\n10,1,down,0\n"
    response = client.post(
        f"{BASE}/positioning/csv",
        params={"measured_at": NOW.isoformat()},
        content=one_run_each,
        headers={**auth["ingest"], "Content-Type": "text/csv"},
    )
    assert response.status_code == 422, response.text
    assert first_loc(response)[:2] == ["body", "csv"]


def test_encoder_samples_detector_preconditions(client, auth, head):
    t0 = NOW.timestamp() - 600
    body = {"t": [t0, t0, t0 + 1], "commanded_deg": [0, 0, 0], "actual_deg": [0, 0, 0]}
    body["motor_deg"] = [0, 0, 0]
    url = f"{BASE}/positioning/samples"
    response = client.post(url, json=body, headers=auth["ingest"])
    assert response.status_code == 422 and first_loc(response) == ["body", "t", 1]
    body["t"] = [t0, t0 + 1, t0 + 2]
    half = client.post(url, json=body, params={"stiffness_nm_per_deg": 5}, headers=auth["ingest"])
    assert half.status_code == 422 and first_loc(half) == ["query", "torque_per_amp_nm"]
    both = {"stiffness_nm_per_deg": 5, "torque_per_amp_nm": 1}
    no_current = client.post(url, json=body, params=both, headers=auth["ingest"])
    assert no_current.status_code == 422 and first_loc(no_current) == ["body", "current_a"]


def test_ids_and_offsets_beyond_32_bits(client, auth, head):
    big = 10**20
    for url in (
        f"/api/v1/alerts/{big}",
        f"/api/v1/webhooks/{big}/deliveries",
        f"/api/v1/heads?offset={big}",
        f"/api/v1/alerts?offset={big}",
        f"{BASE}/backlash?offset={big}",
    ):
        response = client.get(url, headers=auth["admin"])
        assert response.status_code == 422, url
    ack = client.post(f"/api/v1/alerts/{big}/ack", json={}, headers=auth["maintain"])
    assert ack.status_code == 422


def test_drive_geometry_that_overflows(client, auth, head):
    body = {"lead_mm": 1e308, "wheel_teeth": 1000, "backlash_deg": 0.5}
    response = client.post("/api/v1/calc/worm", json=body)
    assert response.status_code == 422 and first_loc(response) == ["body", "lead_mm"]
    put = client.put(f"{BASE}/drive", json={"rated_torque_nm": 1e308}, headers=auth["maintain"])
    assert put.status_code == 422 and first_loc(put) == ["body", "rated_torque_nm"]


def test_search_is_literal(client, auth, head):
    for q in ("_", "%", "DSH_0001"):
        listing = client.get("/api/v1/heads", params={"q": q}, headers=auth["read"]).json()
        assert listing["total"] == 0, q
    assert client.get("/api/v1/heads?q=sh-00", headers=auth["read"]).json()["total"] == 1
