"""Concurrent writers of one axis: every committed reading ends up in the filter state."""

import threading
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from sqlalchemy import func, select

from shimcast.core.units import SECONDS_PER_DAY
from shimcast.estimates.models import AxisEstimate
from shimcast.fleet.service import get_axis
from shimcast.measurements.bulk import CurrentBatch
from shimcast.measurements.models import BacklashMeasurement, CurrentDay, current_samples
from shimcast.measurements.schemas import BacklashIn
from shimcast.pipeline import add_backlash, add_current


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


def test_parallel_current_batches_into_the_same_days(app, head, db_url):
    """Issue 10, finding 2: 4 clients posting 10,000-sample batches into the same days of one
    axis got a 500 (UniqueViolation pk_current_days) and daily features short by 40,000 samples.
    Now the daily features match a recount from the stored samples."""
    if db_url.startswith("sqlite"):
        pytest.skip("SQLite serialises writers itself; the race needs PostgreSQL")
    n_clients, n_batches, per_batch = 4, 3, 10_000
    # From the start of a UTC day five days ago, 4 s apart: 40,000 slots fill two whole days,
    # so every day holds thousands of steady samples whatever the clock says now.
    today_s = datetime.now(UTC).replace(hour=0, minute=0, second=0, microsecond=0).timestamp()
    start_s = today_s - 5 * SECONDS_PER_DAY
    barrier = threading.Barrier(n_clients)
    errors: list[BaseException] = []

    def client(k: int) -> None:
        try:
            for b in range(n_batches):
                # Interleaved times: every client's batch spans the same two days.
                t = start_s + (np.arange(per_batch) * n_clients + k) * 4.0 + b * 0.5
                batch = CurrentBatch(
                    t_s=t,
                    current_a=1.0 + 0.1 * k + 0.01 * np.sin(t),
                    position_deg=(t - start_s) * 2.0,
                    velocity_deg_s=np.full(per_batch, 2.0),
                )
                with app.state.sessionmaker() as session:
                    axis = get_axis(session, "DSH-0001", "A")
                    if b == 0:
                        barrier.wait()
                    add_current(session, axis, batch)
        except BaseException as error:  # noqa: BLE001 - reported below
            errors.append(error)

    threads = [threading.Thread(target=client, args=(k,)) for k in range(n_clients)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors, errors
    with app.state.sessionmaker() as session:
        axis = get_axis(session, "DSH-0001", "A")
        c = current_samples.c
        day = func.floor(c.t_s / SECONDS_PER_DAY).label("day")
        recount = dict(
            session.execute(
                select(day, func.count()).where(c.axis_id == axis.id).group_by(day)
            ).all()
        )
        days = session.scalars(select(CurrentDay).where(CurrentDay.axis_id == axis.id))
        folded = {d.day: d for d in days}
    assert sum(recount.values()) == n_clients * n_batches * per_batch
    assert {int(k): v for k, v in recount.items()} == {k: d.n_samples for k, d in folded.items()}
    assert sum(d.n_constant_velocity for d in folded.values()) > 0.9 * sum(recount.values())
    assert len(folded) == 2
    for stored_day in folded.values():  # a mean of the clients' medians, 1.0 … 1.3 A
        assert stored_day.friction_current_a is not None
        assert 1.0 <= stored_day.friction_current_a <= 1.31
