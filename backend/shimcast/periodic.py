"""The app's background tasks, started and stopped by ``create_app``'s lifespan.

- outbox workers (``alerts.delivery.worker_loop``): send due webhook deliveries;
- the refresh timer: every ``alerts_refresh_interval_s`` each axis's summary is re-derived at the
  present time and judged, so time-based rules (due dates, stale data) fire without new readings;
- the tuning timer: every ``tune_interval_s`` the filter's noise levels are refitted by maximum
  innovation likelihood over the fleet's history and every axis is re-run with them.
Both timers work one transaction per axis, so ingest keeps going meanwhile.
"""

import asyncio
import logging
import threading

import anyio
from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from shimcast import pipeline
from shimcast.alerts.delivery import worker_loop
from shimcast.alerts.hub import AlertHub
from shimcast.config import Settings
from shimcast.fleet.models import Axis

log = logging.getLogger(__name__)


def refresh_all(maker: sessionmaker[Session], stop: threading.Event) -> int:
    """Re-derive and judge every axis at the present time; returns how many were done."""
    with maker() as session:
        axis_ids = session.scalars(select(Axis.id).order_by(Axis.id)).all()
    done = 0
    for axis_id in axis_ids:
        if stop.is_set():
            break
        with maker() as session:
            axis = session.get(Axis, axis_id)
            if axis is None:
                continue
            pipeline.refresh_axis(session, axis)
            done += 1
    return done


def tune_once(maker: sessionmaker[Session]) -> None:
    with maker() as session:
        params = pipeline.retune(session)
    log.info(
        "filter retuned: q=%.3g deg²/day³, fitted=%s, %d readings",
        params.q_deg2_per_day3,
        params.fitted,
        params.n_fit_readings,
    )


async def _refresh_periodically(
    maker: sessionmaker[Session], interval_s: float, stop: threading.Event
) -> None:
    while True:
        await asyncio.sleep(interval_s)
        try:
            await anyio.to_thread.run_sync(refresh_all, maker, stop)
        except Exception:
            log.exception("refreshing the axes for time-based alerts failed")


async def _tune_periodically(maker: sessionmaker[Session], interval_s: float) -> None:
    while True:
        await asyncio.sleep(interval_s)
        try:
            await asyncio.to_thread(tune_once, maker)
        except Exception:  # a failed fit keeps the previous parameters; try again next time
            log.exception("filter tuning failed")


class Periodic:
    """The background tasks of one app."""

    def __init__(self, maker: sessionmaker[Session], settings: Settings, hub: AlertHub):
        self.maker, self.settings, self.hub = maker, settings, hub
        self.tasks: list[asyncio.Task] = []
        self.stop_event = threading.Event()

    def start(self) -> None:
        settings = self.settings
        if settings.alerts_worker_enabled:
            # Outbox workers pick up deliveries left pending by an earlier run.
            sqlite = settings.database_url.startswith("sqlite")
            count = 1 if sqlite else settings.alerts_worker_count
            for _ in range(count):
                self.tasks.append(asyncio.create_task(worker_loop(self.maker, settings, self.hub)))
        if settings.alerts_refresh_enabled:
            self.tasks.append(
                asyncio.create_task(
                    _refresh_periodically(
                        self.maker, settings.alerts_refresh_interval_s, self.stop_event
                    )
                )
            )
        if settings.tune_interval_s > 0:
            self.tasks.append(
                asyncio.create_task(_tune_periodically(self.maker, settings.tune_interval_s))
            )

    async def stop(self) -> None:
        self.stop_event.set()
        for task in self.tasks:
            task.cancel()
        for task in self.tasks:
            try:
                await task
            except asyncio.CancelledError:
                pass
            except Exception:
                log.exception("background task failed")
        self.tasks.clear()
