"""POST …/positioning (JSON and CSV): ISO 230-2 figures stored, and B̄ fed to the filter."""

from datetime import UTC, datetime, timedelta

import pytest

BASE = "/api/v1/heads/DSH-0001/axes/C"
WHEN = (datetime.now(UTC) - timedelta(days=1)).replace(microsecond=0).isoformat()

# Three targets, two runs a direction. Forward runs lag by about 0.002°, backward lead by 0.001°,
# so B_i = x̄↑ − x̄↓ ≈ −0.003 and B̄ = mean(B_i).
RUN = {
    "measured_at": WHEN,
    "temperature_c": 22.0,
    "targets_deg": [0.0, 90.0, 180.0],
    "forward": [[-0.0020, -0.0021, -0.0019], [-0.0022, -0.0020, -0.0021]],
    "backward": [[0.0010, 0.0011, 0.0009], [0.0012, 0.0010, 0.0011]],
}


def test_positioning_run_is_evaluated_and_becomes_a_reading(client, auth, head):
    response = client.post(f"{BASE}/positioning", json=RUN, headers=auth["ingest"])
    assert response.status_code == 201, response.text
    run = response.json()
    up = [(-0.0020 - 0.0022) / 2, (-0.0021 - 0.0020) / 2, (-0.0019 - 0.0021) / 2]
    down = [(0.0010 + 0.0012) / 2, (0.0011 + 0.0010) / 2, (0.0009 + 0.0011) / 2]
    reversal = [u - d for u, d in zip(up, down, strict=True)]
    assert run["figures"]["mean_reversal_value_deg"] == pytest.approx(sum(reversal) / 3)
    assert run["figures"]["reversal_value_deg"] == pytest.approx(max(abs(b) for b in reversal))
    assert [row["target_deg"] for row in run["per_target"]] == [0.0, 90.0, 180.0]
    readings = client.get(f"{BASE}/backlash", headers=auth["read"]).json()
    assert readings["total"] == 1
    item = readings["items"][0]
    assert item["method"] == "iso230_2" and item["positioning_run_id"] == run["id"]
    assert item["backlash_deg"] == pytest.approx(abs(sum(reversal) / 3))
    listing = client.get(f"{BASE}/positioning", headers=auth["read"]).json()
    assert listing["total"] == 1 and listing["items"][0]["id"] == run["id"]


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"forward": [[0.0, 0.0, 0.0]]}, "forward"),  # one run only
        ({"backward": [[0.0, 0.0, 0.0], [0.0, 0.0]]}, "backward"),  # ragged
        ({"targets_deg": [0.0, 180.0, 90.0]}, "targets_deg"),  # not increasing
        ({"targets_deg": [0.0, 90.0, 90.0]}, "targets_deg"),  # duplicate
    ],
)
def test_positioning_rejects_what_the_standard_cannot_evaluate(client, auth, head, change, field):
    response = client.post(f"{BASE}/positioning", json={**RUN, **change}, headers=auth["ingest"])
    assert response.status_code == 422, response.text
    assert response.json()["detail"][0]["loc"][:2] == ["body", field]
    assert client.get(f"{BASE}/backlash", headers=auth["read"]).json()["total"] == 0
    assert client.get(f"{BASE}/positioning", headers=auth["read"]).json()["total"] == 0


def test_positioning_nan_literal(client, auth, head):
    raw = (
        f'{{"measured_at": "{WHEN}", "targets_deg": [0, 90], '
        '"forward": [[0, NaN], [0, 0]], "backward": [[0, 0], [0, 0]]}'
    )
    response = client.post(
        f"{BASE}/positioning",
        content=raw,
        headers={**auth["ingest"], "Content-Type": "application/json"},
    )
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"][:2] == ["body", "forward"]


def test_positioning_csv_upload(client, auth, head):
    lines = ["target,run,direction,deviation"]
    for direction, runs in (("up", RUN["forward"]), ("down", RUN["backward"])):
        for j, run in enumerate(runs, start=1):
            for target, value in zip(RUN["targets_deg"], run, strict=True):
                lines.append(f"{target},{j},{direction},{value}")
    response = client.post(
        f"{BASE}/positioning/csv",
        params={"measured_at": WHEN},
        content="\n".join(lines),
        headers={**auth["ingest"], "Content-Type": "text/csv"},
    )
    assert response.status_code == 201, response.text
    # The same run at the same time is a duplicate of the stored one (natural key): 409.
    again = client.post(f"{BASE}/positioning", json=RUN, headers=auth["ingest"])
    assert again.status_code == 409, again.text
    later = {**RUN, "measured_at": (datetime.fromisoformat(WHEN) + timedelta(hours=1)).isoformat()}
    json_run = client.post(f"{BASE}/positioning", json=later, headers=auth["ingest"]).json()
    assert response.json()["figures"] == pytest.approx(json_run["figures"])
    bad = "\n".join([*lines[:3], "90,1,sideways,0.001", *lines[4:]])
    rejected = client.post(
        f"{BASE}/positioning/csv",
        params={"measured_at": WHEN},
        content=bad,
        headers={**auth["ingest"], "Content-Type": "text/csv"},
    )
    assert rejected.status_code == 422
    assert rejected.json()["detail"][0]["loc"] == ["body", "csv", 4]
