"""Alert events across replicas through PostgreSQL ``LISTEN/NOTIFY``.

A transaction that writes alert events also runs ``pg_notify('shimcast_alert_events', ids)``;
PostgreSQL delivers the notification when, and only if, the transaction commits. Every replica
keeps one connection of its own listening on the channel, reads the events by id from
``alert_events`` and publishes them to its hub (SSE subscribers, outbox workers). The payload is
only ids (a NOTIFY payload is limited to 8000 bytes; the table holds the bodies).

A listener that lost its connection reconnects and first publishes what was committed meanwhile
(every event above the highest id it had seen, minus a margin for ids committed out of order,
without repeating the ones it already published), so a database restart loses no live update.
"""

import asyncio
import logging
from collections import OrderedDict
from functools import partial

import anyio
import psycopg
from sqlalchemy import func, select
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

from shimcast.alerts.hub import AlertHub
from shimcast.alerts.models import AlertEvent

log = logging.getLogger(__name__)

CHANNEL = "shimcast_alert_events"
IDS_PER_NOTIFY = 500  # 500 ids of up to 10 digits stay well below the 8000-byte payload limit
CATCH_UP_MARGIN = 1000  # ids are taken at insert, commits may land out of id order
SEEN_MEMORY = 20_000
RECONNECT_S = (0.2, 0.5, 1.0, 2.0, 5.0)


def notify(session: Session, event_ids: list[int]) -> None:
    """Queue the NOTIFY of ``event_ids`` in the session's transaction (sent on commit)."""
    for start in range(0, len(event_ids), IDS_PER_NOTIFY):
        payload = ",".join(str(i) for i in event_ids[start : start + IDS_PER_NOTIFY])
        session.execute(select(func.pg_notify(CHANNEL, payload)))


def parse_payload(payload: str) -> list[int]:
    return [int(part) for part in payload.split(",") if part.strip().isdigit()]


def load_events(
    maker: sessionmaker[Session],
    *,
    ids: list[int] | None = None,
    after_id: int | None = None,
    limit: int = 1000,
) -> list[tuple[int, dict]]:
    """``(id, payload)`` of the given events, or of those after ``after_id``, in id order."""
    query = select(AlertEvent.id, AlertEvent.payload).order_by(AlertEvent.id).limit(limit)
    if ids is not None:
        query = query.where(AlertEvent.id.in_(ids))
    if after_id is not None:
        query = query.where(AlertEvent.id > after_id)
    with maker() as session:
        return [(row.id, row.payload) for row in session.execute(query)]


def newest_event_id(maker: sessionmaker[Session]) -> int:
    with maker() as session:
        return session.scalar(select(func.max(AlertEvent.id))) or 0


def libpq_url(database_url: str) -> str:
    """The SQLAlchemy URL (``postgresql+psycopg://…``) as a libpq conninfo URL."""
    return make_url(database_url).set(drivername="postgresql").render_as_string(False)


class Listener:
    """One replica's listening connection; ``ready`` is set while it is subscribed."""

    def __init__(self, database_url: str, maker: sessionmaker[Session], hub: AlertHub):
        self.conninfo = libpq_url(database_url)
        self.maker, self.hub = maker, hub
        self.ready = asyncio.Event()
        self.seen: OrderedDict[int, None] = OrderedDict()
        self.highest_id = 0

    def _publish(self, events: list[tuple[int, dict]]) -> None:
        for event_id, message in events:
            if event_id in self.seen:
                continue
            self.seen[event_id] = None
            if len(self.seen) > SEEN_MEMORY:
                self.seen.popitem(last=False)
            self.highest_id = max(self.highest_id, event_id)
            self.hub.publish(event_id, message)
        if events:
            self.hub.wake_workers()

    async def _catch_up(self) -> None:
        after = max(self.highest_id - CATCH_UP_MARGIN, 0)
        while True:
            load = partial(load_events, self.maker, after_id=after)
            events = await anyio.to_thread.run_sync(load)
            self._publish(events)
            if len(events) < 1000:
                return
            after = events[-1][0]

    async def run(self) -> None:
        """Listen until cancelled, reconnecting after any connection failure."""
        failures = 0
        started = False
        while True:
            try:
                if not started:
                    self.highest_id = await anyio.to_thread.run_sync(newest_event_id, self.maker)
                    started = True
                async with await psycopg.AsyncConnection.connect(
                    self.conninfo, autocommit=True
                ) as connection:
                    await connection.execute(f"LISTEN {CHANNEL}")
                    if failures:
                        await self._catch_up()
                    failures = 0
                    self.ready.set()
                    async for note in connection.notifies():
                        ids = parse_payload(note.payload)
                        load = partial(load_events, self.maker, ids=ids)
                        events = await anyio.to_thread.run_sync(load)
                        self._publish(events)
            except asyncio.CancelledError:
                raise
            except Exception as error:  # the database restarted or the network dropped
                self.ready.clear()
                delay = RECONNECT_S[min(failures, len(RECONNECT_S) - 1)]
                failures += 1
                log.warning(
                    "alert event listener lost its connection (%s); retry in %s s", error, delay
                )
                await asyncio.sleep(delay)
