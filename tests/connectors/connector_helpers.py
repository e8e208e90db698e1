"""Helpers shared by the connector tests (sources through the API, stored rows)."""

from collections import defaultdict

from sqlalchemy import select

from shimcast.fleet.models import Axis, Head
from shimcast.measurements.models import current_samples

MAPPING = {
    "A": {"angle": "LB1actw", "load": "LB1load"},
    "C": {"angle": "LC3actw", "load": "LC3load", "rated_current_a": 20.0},
}
ITEM_AXIS = {"LB1actw": "A", "LB1load": "A", "LC3actw": "C", "LC3load": "C"}


def create_source(client, auth, url, axes=MAPPING, **extra) -> dict:
    kind = "opcua" if url.startswith("opc.tcp") else "mtconnect"
    body = {"kind": kind, "url": url, "serial": "DSH-0001", "axes": axes, **extra}
    response = client.post("/api/v1/sources", json=body, headers=auth["admin"])
    assert response.status_code == 201, response.text
    return response.json()


def status(client, auth, source_id) -> dict:
    return client.get(f"/api/v1/sources/{source_id}", headers=auth["read"]).json()["status"]


def stored_rows(session, head_serial="DSH-0001") -> dict[str, list[tuple]]:
    query = select(Axis.id, Axis.name).join(Head).where(Head.serial == head_serial)
    axes = {axis_id: name for axis_id, name in session.execute(query)}
    columns = current_samples.c
    rows = session.execute(
        select(
            columns.axis_id, columns.t_s, columns.current_a, columns.load_pct, columns.position_deg
        )
    ).all()
    out = defaultdict(list)
    for axis_id, *values in rows:
        out[axes[axis_id]].append(tuple(values))
    return out


def expected_rows(capture_rows) -> dict[str, int]:
    """Rows per axis: one per run of equal timestamps that brought a number of the axis."""
    count = defaultdict(int)
    last_time = {}
    for timestamp, item_id, value in capture_rows:
        axis = ITEM_AXIS.get(item_id)
        if axis is None or value == "UNAVAILABLE":
            continue
        if last_time.get(axis) != timestamp:
            count[axis] += 1
            last_time[axis] = timestamp
    return dict(count)


def mapped(rows):
    return [r for r in rows if r[1] in ITEM_AXIS]
