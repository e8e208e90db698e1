"""POST …/positioning/samples: dual-encoder reversals become reversal_probe readings."""

import time

import numpy as np
import pytest

from shimcast.sim.encoders import simulate_drive

BASE = "/api/v1/heads/DSH-0001/axes/A"


def sampled(backlash_deg: float, hours: float = 3.0) -> dict:
    start = time.time() - hours * 3600 - 600
    sim = simulate_drive(
        seed=5, duration_s=hours * 3600, sample_rate_hz=10, backlash_deg=backlash_deg, t0_s=start
    )
    return {
        "t": sim["t_s"].tolist(),
        "commanded_deg": sim["commanded_deg"].tolist(),
        "actual_deg": sim["actual_deg"].tolist(),
        "motor_deg": sim["motor_deg"].tolist(),
        "current_a": sim["current_a"].tolist(),
    }


def correction() -> dict:
    # The simulator's default drive (ratio 60 = the default axis): 2e5 N·m/deg, 45 N·m/A.
    return {"stiffness_nm_per_deg": 2.0e5, "torque_per_amp_nm": 45.0}


def test_reversals_become_readings_once(client, auth, head):
    body = sampled(0.004)
    url = f"{BASE}/positioning/samples"
    response = client.post(url, json=body, params=correction(), headers=auth["ingest"])
    assert response.status_code == 201, response.text
    out = response.json()
    assert out["accepted_reversals"] >= 10 and out["accepted"] == len(out["readings"]) >= 1
    values = np.array([r["backlash_deg"] for r in out["readings"]])
    assert np.median(values) == pytest.approx(0.004, rel=0.10)
    stored = client.get(f"{BASE}/backlash", headers=auth["read"]).json()
    assert stored["total"] == out["accepted"]
    assert {item["method"] for item in stored["items"]} == {"reversal_probe"}
    assert all(item["spread_deg"] is not None for item in stored["items"])
    again = client.post(url, json=body, params=correction(), headers=auth["ingest"]).json()
    assert again["accepted"] == 0 and again["duplicates"] == out["accepted"]


def test_encoder_samples_validation(client, auth, head):
    body = sampled(0.004, hours=0.2)
    url = f"{BASE}/positioning/samples"
    short = {**body, "motor_deg": body["motor_deg"][:-1]}
    response = client.post(url, json=short, headers=auth["ingest"])
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"] == ["body", "motor_deg"]
    missing = {k: v for k, v in body.items() if k != "actual_deg"}
    response = client.post(url, json=missing, headers=auth["ingest"])
    assert response.json()["detail"][0]["loc"] == ["body", "actual_deg"]
    backwards = {**body, "t": body["t"][::-1]}
    response = client.post(url, json=backwards, headers=auth["ingest"])
    assert response.status_code == 422 and response.json()["detail"][0]["loc"] == ["body", "t", 1]
    assert client.post(url, json=body, headers=auth["read"]).status_code == 403
    assert client.get(f"{BASE}/backlash", headers=auth["read"]).json()["total"] == 0
