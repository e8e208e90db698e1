"""Concurrent writers of one axis: every committed reading ends up in the filter state."""

import threading
from datetime import UTC, datetime, timedelta

import pytest
from sqlalchemy import func, select

from shimcast.estimates.models import AxisEstimate
from shimcast.fleet.service import get_axis
from shimcast.measurements.models import BacklashMeasurement
from shimcast.measurements.schemas import BacklashIn
from shimcast.pipeline import add_backlash


def test_parallel_posts_lose_no_reading(app, head, db_url):
    if db_url.startswith("sqlite"):
        pytest.skip("row locks are PostgreSQL's; SQLite serialises writers itself")
    start = datetime.now(UTC) - timedelta(days=100)
    n_threads, per_thread = 6, 5
    barrier = threading.Barrier(n_threads)
    errors: list[BaseException] = []

    def writer(k: int) -> None:
        try:
            with app.state.sessionmaker() as session:
                axis = get_axis(session, "DSH-0001", "A")
                rows = [
                    BacklashIn(
                        measured_at=start + timedelta(days=i * n_threads + k),
                        backlash_deg=0.001 + 1e-5 * (i * n_threads + k),
                        method="laser_interferometer",
                    )
                    for i in range(per_thread)
                ]
                barrier.wait()
                add_backlash(session, axis, rows)
        except BaseException as error:  # noqa: BLE001 - reported below
            errors.append(error)

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(n_threads)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors
    with app.state.sessionmaker() as session:
        axis = get_axis(session, "DSH-0001", "A")
        stored = session.scalar(
            select(func.count(BacklashMeasurement.id)).where(BacklashMeasurement.axis_id == axis.id)
        )
        estimate = session.get(AxisEstimate, axis.id)
    assert stored == n_threads * per_thread
    assert estimate.n_readings == stored
