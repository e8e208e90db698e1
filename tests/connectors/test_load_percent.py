"""Load in percent without a rated current: stored with its unit, friction days in percent."""

import time

import numpy as np
import pytest
from connector_helpers import (  # noqa: F401 (fixtures are found by name)
    agent,
    create_source,
    devices_xml,
    drive,
    drive_loop,
    okuma_rows,
    settings,
    streams_schema,
)
from sqlalchemy import select

from shimcast.measurements.bulk import CurrentBatch
from shimcast.measurements.models import CurrentDay
from shimcast.sources.polls import Poll, record_poll


def test_load_only_samples_make_friction_days_in_percent(client, auth, head, session):
    source = create_source(
        client, auth, "http://127.0.0.1:9", axes={"A": {"angle": "a", "load": "l"}}
    )
    day_start = (time.time() // 86_400 - 2) * 86_400
    t = day_start + 3600 + np.arange(200.0)
    position = 1.0 * (t - t[0])  # 1°/s: steady speed
    load = 30.0 + 0.5 * np.sin(np.arange(200) / 7)
    batch = CurrentBatch(
        t_s=t, current_a=None, position_deg=position, velocity_deg_s=None, load_pct=load
    )
    record_poll(session, source["id"], Poll(samples={"A": [batch]}, last_sequence=200))

    days = session.scalars(select(CurrentDay)).all()
    assert len(days) == 1 and days[0].friction_current_a is None
    assert days[0].friction_load_pct == pytest.approx(float(np.median(np.abs(load))), rel=0.02)
    assert days[0].n_steady_load > 100
    listing = client.get(
        "/api/v1/heads/DSH-0001/axes/A/current", params={"limit": 1}, headers=auth["read"]
    ).json()
    assert listing["total"] == 200
    assert listing["items"][0]["current_a"] is None and listing["items"][0]["load_pct"] > 29
    history = client.get("/api/v1/heads/DSH-0001/axes/A/history", headers=auth["read"]).json()
    assert history["friction"] is not None  # tracked in percent
    status = client.get(f"/api/v1/sources/{source['id']}", headers=auth["read"]).json()["status"]
    assert status["samples"] == 200 and status["last_sequence"] == 200
