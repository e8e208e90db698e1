"""Alert delivery: latency from the reading that crosses the limit to the receiver, and outbox
throughput, on PostgreSQL.

In one run, on a fresh PostgreSQL database (``shimcast_bench_alerts``) and the real server (uvicorn
subprocess, outbox workers in its lifespan):
  1. latency: ``--trials`` times, a new head and a webhook subscription (min_severity critical)
     to a fast receiver in this process; POST one batch of 20 readings at 1.3x the limit
     (the request that crosses it) and time until the receiver has the signed
     ``alert.firing`` of ``limit_exceeded`` for that head. Also the POST's own time.
  2. throughput: ``--events`` deliveries (alerts, events and outbox rows written by this script
     in one transaction, as the service would) to the same receiver; time from that commit until
     the receiver has every distinct ``webhook-id`` and until the database marks all delivered.
     Repeated for each ``--workers`` count (SHIMCAST_ALERTS_WORKER_COUNT of the server).

    .venv/bin/python bench/alerts.py [--trials 30] [--events 10000] [--workers 1 4]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import statistics
import sys
import threading
import time
import uuid
from datetime import UTC, datetime, timedelta
from pathlib import Path

import httpx
import orjson

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _server import create_key, fresh_database, running_server  # noqa: E402

LIMIT_DEG = 0.005


class FastReceiver:
    """A minimal HTTP/1.1 keep-alive receiver on asyncio in a thread: records arrival per id."""

    def __init__(self) -> None:
        self.arrivals: dict[str, tuple[float, bytes]] = {}
        self.requests = 0
        self.loop = asyncio.new_event_loop()
        self.ready = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.port = 0

    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            while True:
                head = await reader.readuntil(b"\r\n\r\n")
                length = 0
                webhook_id = ""
                for line in head.split(b"\r\n")[1:]:
                    name, _, value = line.partition(b":")
                    name = name.strip().lower()
                    if name == b"content-length":
                        length = int(value)
                    elif name == b"webhook-id":
                        webhook_id = value.strip().decode()
                body = await reader.readexactly(length) if length else b""
                self.requests += 1
                self.arrivals.setdefault(webhook_id, (time.perf_counter(), body))
                writer.write(b"HTTP/1.1 204 No Content\r\ncontent-length: 0\r\n\r\n")
                await writer.drain()
        except (asyncio.IncompleteReadError, ConnectionError):
            pass
        finally:
            writer.close()

    def _run(self) -> None:
        asyncio.set_event_loop(self.loop)
        server = self.loop.run_until_complete(
            asyncio.start_server(self._handle, "127.0.0.1", 0, backlog=1024)
        )
        self.port = server.sockets[0].getsockname()[1]
        self.ready.set()
        self.loop.run_forever()

    def start(self) -> FastReceiver:
        self.thread.start()
        self.ready.wait(5)
        return self

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/hook"


def readings_body() -> dict:
    now = datetime.now(UTC)
    return {
        "measurements": [
            {
                "measured_at": (now - timedelta(days=2 * (19 - i))).isoformat(),
                "backlash_deg": 1.3 * LIMIT_DEG,
                "method": "laser_interferometer",
            }
            for i in range(20)
        ]
    }


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def bench_latency(url: str, trials: int) -> dict:
    receiver = FastReceiver().start()
    admin = {"Authorization": f"Bearer {create_key(url, 'admin')}"}
    latencies, post_times = [], []
    with running_server(url) as base, httpx.Client(base_url=base, timeout=30) as http:
        http.post(
            "/api/v1/webhooks",
            json={"url": receiver.url, "min_severity": "critical"},
            headers=admin,
        ).raise_for_status()
        for trial in range(trials + 1):
            serial = f"LAT-{trial:04d}"
            http.post("/api/v1/heads", json={"serial": serial}, headers=admin).raise_for_status()
            before = set(receiver.arrivals)
            started = time.perf_counter()
            response = http.post(
                f"/api/v1/heads/{serial}/axes/A/backlash", json=readings_body(), headers=admin
            )
            posted = time.perf_counter()
            response.raise_for_status()
            deadline = time.monotonic() + 30
            arrival = None
            while arrival is None and time.monotonic() < deadline:
                for webhook_id in set(receiver.arrivals) - before:
                    at, body = receiver.arrivals[webhook_id]
                    message = orjson.loads(body)
                    if message["alert"]["serial"] == serial:
                        arrival = at
                time.sleep(0.001)
            if arrival is None:
                raise RuntimeError(f"trial {trial}: no delivery within 30 s")
            if trial == 0:
                continue  # warm-up: first request of the process
            latencies.append(arrival - started)
            post_times.append(posted - started)
    return {
        "trials": trials,
        "latency_p50_s": statistics.median(latencies),
        "latency_p90_s": percentile(latencies, 0.9),
        "latency_max_s": max(latencies),
        "post_p50_s": statistics.median(post_times),
        "after_response_p50_s": statistics.median(
            [a - p for a, p in zip(latencies, post_times, strict=True)]
        ),
    }


def seed_outbox(url: str, n_events: int, receiver_url: str) -> tuple[float, list[str]]:
    """n alerts (resolved), n events and n deliveries in one transaction; returns commit time."""
    from sqlalchemy import insert, select

    from shimcast.alerts.models import Alert, AlertEvent, WebhookDelivery, WebhookSubscription
    from shimcast.alerts.webhooks import new_secret
    from shimcast.database import make_engine, make_sessionmaker, utcnow
    from shimcast.fleet.models import Axis, Head

    engine = make_engine(url)
    with make_sessionmaker(engine).begin() as session:
        serial = f"TPUT-{uuid.uuid4().hex[:6]}"
        head = Head(serial=serial, name="", machine="", site="Bench")
        head.axes.append(Axis(name="A"))
        session.add(head)
        subscription = WebhookSubscription(
            url=receiver_url, secret=new_secret(), min_severity="warning"
        )
        session.add(subscription)
        session.flush()
        axis_id = head.axes[0].id
        now = utcnow()
        alert_ids = session.scalars(
            insert(Alert).returning(Alert.id),
            [
                {
                    "axis_id": axis_id,
                    "rule": "limit_exceeded",
                    "severity": "critical",
                    "status": "resolved",
                    "summary": f"{serial} A: bench alert {i}",
                    "details": {"backlash_deg": 0.0065, "limit_deg": LIMIT_DEG},
                    "started_at": now,
                    "updated_at": now,
                    "resolved_at": now,
                }
                for i in range(n_events)
            ],
        ).all()
        uids = [uuid.uuid4().hex for _ in alert_ids]
        events = [
            {
                "uid": uid,
                "alert_id": alert_id,
                "type": "alert.resolved",
                "payload": {
                    "type": "alert.resolved",
                    "alert": {
                        "id": alert_id,
                        "rule": "limit_exceeded",
                        "severity": "critical",
                        "status": "resolved",
                        "serial": serial,
                        "axis": "A",
                        "site": "Bench",
                        "summary": "bench",
                        "started_at": now.isoformat(),
                        "resolved_at": now.isoformat(),
                        "details": {"backlash_deg": 0.0065, "limit_deg": LIMIT_DEG},
                    },
                },
                "created_at": now,
            }
            for uid, alert_id in zip(uids, alert_ids, strict=True)
        ]
        event_ids = session.scalars(insert(AlertEvent).returning(AlertEvent.id), events).all()
        webhook_ids = [f"msg_{uid}_{subscription.id}" for uid in uids]
        session.execute(
            insert(WebhookDelivery),
            [
                {
                    "event_id": event_id,
                    "subscription_id": subscription.id,
                    "webhook_id": webhook_id,
                    "status": "pending",
                    "attempts": 0,
                    "next_attempt_at": now,
                    "created_at": now,
                }
                for event_id, webhook_id in zip(event_ids, webhook_ids, strict=True)
            ],
        )
        # Other subscriptions (from the latency part) would also be due: keep only this one.
        others = select(WebhookSubscription.id).where(WebhookSubscription.id != subscription.id)
        session.query(WebhookSubscription).filter(WebhookSubscription.id.in_(others)).delete(
            synchronize_session=False
        )
    committed = time.perf_counter()
    engine.dispose()
    return committed, webhook_ids


def delivered_count(url: str, webhook_ids: list[str]) -> int:
    import psycopg

    dsn = url.replace("postgresql+psycopg://", "postgresql://")
    with psycopg.connect(dsn) as connection:
        return connection.execute(
            "SELECT count(*) FROM webhook_deliveries WHERE status = 'delivered' "
            "AND webhook_id = ANY(%s)",
            (webhook_ids,),
        ).fetchone()[0]


def bench_throughput(url: str, n_events: int, workers: int) -> dict:
    receiver = FastReceiver().start()
    os.environ["SHIMCAST_ALERTS_WORKER_COUNT"] = str(workers)
    os.environ["SHIMCAST_ALERTS_REFRESH_ENABLED"] = "false"
    os.environ["SHIMCAST_WEBHOOK_ALLOWED_NETWORKS"] = "127.0.0.0/8"  # the receiver is local
    try:
        with running_server(url):
            committed, webhook_ids = seed_outbox(url, n_events, receiver.url)
            wanted = set(webhook_ids)
            deadline = time.monotonic() + 600
            while not wanted <= receiver.arrivals.keys():
                if time.monotonic() > deadline:
                    raise RuntimeError("outbox not drained within 600 s")
                time.sleep(0.01)
            received = max(receiver.arrivals[w][0] for w in wanted) - committed
            first = min(receiver.arrivals[w][0] for w in wanted) - committed
            while delivered_count(url, webhook_ids) < n_events:
                time.sleep(0.05)
            recorded = time.perf_counter() - committed
    finally:
        os.environ.pop("SHIMCAST_ALERTS_WORKER_COUNT", None)
        os.environ.pop("SHIMCAST_ALERTS_REFRESH_ENABLED", None)
        os.environ.pop("SHIMCAST_WEBHOOK_ALLOWED_NETWORKS", None)
    return {
        "workers": workers,
        "events": n_events,
        "first_arrival_s": first,
        "all_received_s": received,
        "all_recorded_s": recorded,
        "events_per_s_received": n_events / (received - first),
        "events_per_s_end_to_end": n_events / recorded,
        "requests": receiver.requests,
        "duplicates": receiver.requests - len(receiver.arrivals),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--events", type=int, default=10_000)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 4])
    args = parser.parse_args()

    with fresh_database("alerts") as url:
        latency = bench_latency(url, args.trials)
        print(
            f"latency over {latency['trials']} trials (POST crossing the limit → receiver): "
            f"p50 {latency['latency_p50_s'] * 1000:.0f} ms, "
            f"p90 {latency['latency_p90_s'] * 1000:.0f} ms, "
            f"max {latency['latency_max_s'] * 1000:.0f} ms; "
            f"of which the POST itself p50 {latency['post_p50_s'] * 1000:.0f} ms, "
            f"response → receiver p50 {latency['after_response_p50_s'] * 1000:.0f} ms"
        )
        for workers in args.workers:
            result = bench_throughput(url, args.events, workers)
            print(
                f"outbox {result['events']} events, {workers} worker(s): first after "
                f"{result['first_arrival_s']:.2f} s, all received after "
                f"{result['all_received_s']:.2f} s "
                f"({result['events_per_s_received']:.0f} events/s while sending), all marked "
                f"delivered after {result['all_recorded_s']:.2f} s "
                f"({result['events_per_s_end_to_end']:.0f} events/s end to end); "
                f"{result['requests']} requests, {result['duplicates']} duplicates"
            )


if __name__ == "__main__":
    main()
