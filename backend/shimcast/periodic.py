"""The app's background tasks, started and stopped by ``create_app``'s lifespan.

- outbox workers (``alerts.delivery.worker_loop``): send due webhook deliveries;
- the refresh timer: every ``alerts_refresh_interval_s`` each axis's summary is re-derived at the
  present time and judged, so time-based rules (due dates, stale data) fire without new readings;
- the tuning timer: every ``tune_interval_s`` the filter's noise levels are refitted by maximum
  innovation likelihood over the fleet's history and every axis is re-run with them;
- the samples upkeep: every ``samples_upkeep_interval_s`` monthly partitions of motor current are
  created ahead and the retention applied (``measurements.partitions``);
- the alert event listener (PostgreSQL): events committed by any replica reach this one's hub.
The refresh and tuning timers work one transaction per axis, so ingest keeps going meanwhile.
The three timers run in the leader only.
"""

import asyncio
import logging
import threading
from functools import partial

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from shimcast import pipeline
from shimcast.alerts.delivery import worker_loop
from shimcast.alerts.fanout import Listener, libpq_url
from shimcast.alerts.hub import AlertHub
from shimcast.config import Settings
from shimcast.fleet.models import Axis
from shimcast.leader import Leadership, every
from shimcast.measurements import partitions

log = logging.getLogger(__name__)

STOP_TIMEOUT_S = 20.0
"""Longest wait for background tasks at shutdown: above one webhook timeout (10 s by default),
so a worker's batch in flight is still recorded."""
RELEASE_TIMEOUT_S = 5.0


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


def maintain_samples(maker: sessionmaker[Session], settings: Settings) -> None:
    """Motor-current upkeep: partitions ahead (PostgreSQL) and retention, if one is set."""
    with maker.begin() as session:
        connection = session.connection()
        if connection.dialect.name == "postgresql":
            created = partitions.upkeep(connection, settings.current_partitions_ahead_months)
            if created:
                log.info("current_samples: partitions created for %s", created)
    if settings.current_retention_days is not None:
        with maker.begin() as session:
            dropped, deleted = partitions.apply_retention(
                session.connection(), settings.current_retention_days
            )
        if dropped or deleted:
            log.info("current_samples retention: dropped %s, deleted %d rows", dropped, deleted)


class Periodic:
    """The background tasks of one app.

    Outbox workers and the event listener run in every replica; the timers (refresh, tuning,
    samples upkeep) only in the leader (``shimcast.leader``), so they run once per interval
    however many replicas there are.
    """

    def __init__(
        self,
        maker: sessionmaker[Session],
        settings: Settings,
        hub: AlertHub,
        listener: Listener | None = None,
    ):
        self.maker, self.settings, self.hub, self.listener = maker, settings, hub, listener
        self.tasks: list[asyncio.Task] = []
        self.stop_event = threading.Event()
        sqlite = settings.database_url.startswith("sqlite")
        self.leadership = Leadership(
            None if sqlite else libpq_url(settings.database_url), settings.leader_poll_s
        )

    def start(self) -> None:
        settings, maker = self.settings, self.maker
        spawn = self.tasks.append
        if self.listener is not None:
            spawn(asyncio.create_task(self.listener.run(), name="event-listener"))
        if settings.alerts_worker_enabled:
            # Outbox workers pick up deliveries left pending by an earlier run.
            sqlite = settings.database_url.startswith("sqlite")
            count = 1 if sqlite else settings.alerts_worker_count
            for _ in range(count):
                spawn(
                    asyncio.create_task(
                        worker_loop(maker, settings, self.hub), name="outbox-worker"
                    )
                )
        spawn(asyncio.create_task(self.leadership.run(), name="leader-election"))
        timers = []
        if settings.alerts_refresh_enabled:
            refresh = partial(refresh_all, maker, self.stop_event)
            timers.append(every("alerts_refresh", settings.alerts_refresh_interval_s, refresh))
        if settings.tune_interval_s > 0:
            timers.append(every("tuning", settings.tune_interval_s, partial(tune_once, maker)))
        if settings.samples_upkeep_interval_s > 0:
            upkeep = partial(maintain_samples, maker, settings)
            timers.append(
                every("samples_upkeep", settings.samples_upkeep_interval_s, upkeep, at_start=True)
            )
        for timer in timers:
            spawn(asyncio.create_task(timer(self.leadership), name=f"timer-{timer.__name__}"))

    async def stop(self) -> None:
        """Cancel every task and wait for them, but never longer than ``STOP_TIMEOUT_S``.

        A worker finishes the batch it is sending first (at most one webhook timeout); a task
        still running past the bound is logged by name and left behind, so shutdown (Ctrl-C,
        a replica stopped by its orchestrator) cannot hang on one stuck connection."""
        self.stop_event.set()
        for task in self.tasks:
            task.cancel()
        if self.tasks:
            done, pending = await asyncio.wait(self.tasks, timeout=STOP_TIMEOUT_S)
            for task in done:
                if not task.cancelled() and task.exception() is not None:
                    log.error(
                        "background task %s failed", task.get_name(), exc_info=task.exception()
                    )
            if pending:
                names = ", ".join(sorted(task.get_name() for task in pending))
                log.error(
                    "background tasks still running %s s after shutdown: %s", STOP_TIMEOUT_S, names
                )
        self.tasks.clear()
        try:
            await asyncio.wait_for(self.leadership.release(), RELEASE_TIMEOUT_S)
        except TimeoutError:
            log.error(
                "leader lock not released within %s s; the server frees it with the connection",
                RELEASE_TIMEOUT_S,
            )
