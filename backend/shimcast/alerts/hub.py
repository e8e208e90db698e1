"""In-process fan-out of committed alert events: SSE subscribers and the outbox workers' wake-up.

Routes run in a threadpool, so ``publish`` may be called from any thread; every subscriber's
queue belongs to an event loop and is only touched from that loop (``call_soon_threadsafe``).

On SQLite (one process) a commit publishes its events here directly. On PostgreSQL a commit
only NOTIFYs their ids (``alerts/fanout.py``) and every replica's listener publishes them to its
own hub, the writer's included, so each subscriber gets every event once, whichever replica
wrote it.
"""

import asyncio
import contextlib
import logging
from dataclasses import dataclass, field

from shimcast.config import Settings

log = logging.getLogger(__name__)

SUBSCRIBER_QUEUE_SIZE = 1000


def _running_loop() -> asyncio.AbstractEventLoop | None:
    try:
        return asyncio.get_running_loop()
    except RuntimeError:
        return None


def _call_in_loop(loop: asyncio.AbstractEventLoop, callback, *args) -> None:
    if loop.is_closed():
        return
    if _running_loop() is loop:
        callback(*args)
    else:
        # The loop may close between the check and the call.
        with contextlib.suppress(RuntimeError):
            loop.call_soon_threadsafe(callback, *args)


@dataclass(eq=False)
class Subscriber:
    loop: asyncio.AbstractEventLoop
    queue: asyncio.Queue
    dropped: int = 0

    def offer(self, item: tuple[int, dict]) -> None:
        try:
            self.queue.put_nowait(item)
        except asyncio.QueueFull:  # a stalled client must not grow memory without bound
            self.dropped += 1


@dataclass(eq=False)
class AlertHub:
    """Per-app broker. ``settings`` gives the alert rules their thresholds."""

    settings: Settings
    subscribers: set[Subscriber] = field(default_factory=set)
    wakers: list[tuple[asyncio.AbstractEventLoop, asyncio.Event]] = field(default_factory=list)

    def subscribe(self) -> Subscriber:
        subscriber = Subscriber(asyncio.get_running_loop(), asyncio.Queue(SUBSCRIBER_QUEUE_SIZE))
        self.subscribers.add(subscriber)
        return subscriber

    def unsubscribe(self, subscriber: Subscriber) -> None:
        self.subscribers.discard(subscriber)

    @property
    def local_fanout(self) -> bool:
        """True on SQLite: commits publish here directly instead of through NOTIFY."""
        return self.settings.database_url.startswith("sqlite")

    def publish(self, event_id: int, message: dict) -> None:
        """Hand a committed event (its id and ``{"type", "alert"}``) to every live subscriber."""
        for subscriber in list(self.subscribers):
            _call_in_loop(subscriber.loop, subscriber.offer, (event_id, message))

    def add_waker(self) -> asyncio.Event:
        event = asyncio.Event()
        self.wakers.append((asyncio.get_running_loop(), event))
        return event

    def remove_waker(self, event: asyncio.Event) -> None:
        self.wakers = [(loop, e) for loop, e in self.wakers if e is not event]

    def wake_workers(self) -> None:
        for loop, event in list(self.wakers):
            _call_in_loop(loop, event.set)
