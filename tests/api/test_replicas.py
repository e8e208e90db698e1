"""Two real ``shimcast serve`` processes on one PostgreSQL behave as one service: the periodic
jobs run once per interval (one leader, taken over when it dies), an SSE client on replica B
sees an alert caused by a write on replica A within a second, and no webhook is sent twice."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import factories
import httpx
import pytest
from alerts_helpers import LIMIT_DEG, Receiver, free_port, readings, wait_until
from prometheus_client.parser import text_string_to_metric_families

from shimcast.auth.service import create_key
from shimcast.database import make_engine, make_sessionmaker

SHIMCAST = str(Path(sys.executable).parent / "shimcast")
REFRESH_S = 0.5


class Replica:
    def __init__(self, name: str, url: str, log_dir: Path):
        self.name = name
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = {k: v for k, v in os.environ.items() if not k.startswith("SHIMCAST_")}
        env.update(
            SHIMCAST_DATABASE_URL=url,
            SHIMCAST_ALERTS_REFRESH_INTERVAL_S=str(REFRESH_S),
            SHIMCAST_ALERTS_WORKER_COUNT="2",
            SHIMCAST_ALERTS_WORKER_POLL_S="0.2",
            SHIMCAST_WEBHOOK_RETRY_BASE_S="0.2",
            SHIMCAST_LEADER_POLL_S="0.2",
            SHIMCAST_TUNE_INTERVAL_S="0",
            SHIMCAST_LOG_LEVEL="info",
            # The test's webhook receiver listens on loopback, which targets refuse by default.
            SHIMCAST_WEBHOOK_ALLOWED_NETWORKS="127.0.0.0/8",
        )
        self.log_path = log_dir / f"{name}.log"
        self.log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.process = subprocess.Popen(
            [SHIMCAST, "serve", "--host", "127.0.0.1", "--port", str(self.port)],
            env=env,
            stdout=self.log,
            stderr=subprocess.STDOUT,
        )

    def wait_ready(self) -> None:
        def up():
            if self.process.poll() is not None:
                raise AssertionError(f"{self.name} exited: {self.log_path.read_text()[-2000:]}")
            try:
                return httpx.get(f"{self.url}/api/v1/health", timeout=1).status_code == 200
            except httpx.HTTPError:
                return False

        wait_until(up, 150, 0.1, f"{self.name} to serve")  # imports are slow on a busy machine

    def metrics(self, headers) -> dict[tuple[str, tuple], float]:
        response = httpx.get(f"{self.url}/metrics", headers=headers, timeout=5)
        response.raise_for_status()
        return {
            (s.name, tuple(sorted(s.labels.items()))): s.value
            for family in text_string_to_metric_families(response.text)
            for s in family.samples
        }

    def refresh_runs(self, headers) -> float:
        return self.metrics(headers).get(
            ("shimcast_periodic_runs_total", (("task", "alerts_refresh"),)), 0.0
        )

    def leads(self, headers) -> bool:
        return self.metrics(headers).get(("shimcast_leader", ()), 0.0) == 1.0

    def stop(self, sig=signal.SIGTERM) -> None:
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(15)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(5)
        self.log.close()


@pytest.fixture(scope="module")
def cluster(postgres_database, tmp_path_factory):
    factories.empty_postgres(postgres_database)
    app_engine = make_engine(postgres_database)
    with make_sessionmaker(app_engine)() as session:
        keys = {s: create_key(session, s, f"replicas-{s}")[1] for s in ("read", "ingest", "admin")}
    app_engine.dispose()
    log_dir = tmp_path_factory.mktemp("replicas")
    replicas = [Replica(name, postgres_database, log_dir) for name in ("A", "B")]
    try:
        for replica in replicas:  # started together: the migration lock serialises them
            replica.wait_ready()
        auth = {s: {"Authorization": f"Bearer {k}"} for s, k in keys.items()}
        yield replicas, auth
    finally:
        for replica in replicas:
            replica.stop()


def post_exceeding(base_url: str, headers, serial: str) -> httpx.Response:
    with httpx.Client(base_url=base_url, timeout=30) as http:
        created = http.post("/api/v1/heads", json={"serial": serial}, headers=headers["admin"])
        assert created.status_code == 201, created.text
        return http.post(
            f"/api/v1/heads/{serial}/axes/A/backlash",
            json=readings([1.3 * LIMIT_DEG] * 20),
            headers=headers["ingest"],
        )


def test_sse_on_b_sees_an_alert_written_on_a_within_a_second(cluster):
    (a, b), auth = cluster
    arrivals: list[tuple[float, dict]] = []
    connected = threading.Event()

    def listen():
        with (
            httpx.Client(timeout=30) as http,
            http.stream("GET", f"{b.url}/api/v1/events", headers=auth["read"]) as stream,
        ):
            for line in stream.iter_lines():
                if line.startswith(": connected"):
                    connected.set()
                elif line.startswith("data:"):
                    arrivals.append((time.monotonic(), json.loads(line[5:])))
                    if len(arrivals) == 1:
                        return

    thread = threading.Thread(target=listen, daemon=True)
    thread.start()
    assert connected.wait(15)
    response = post_exceeding(a.url, auth, "SSE-0001")
    acknowledged = time.monotonic()
    assert response.status_code == 201
    thread.join(10)
    assert len(arrivals) == 1, arrivals  # one alert for the adjustment family
    assert {m["alert"]["serial"] for _, m in arrivals} == {"SSE-0001"}
    latency_s = max(t for t, _ in arrivals) - acknowledged
    assert latency_s < 1.0, f"B saw A's alert {latency_s:.3f} s after A acknowledged the write"


def test_two_replicas_send_each_webhook_once(cluster):
    (a, b), auth = cluster
    with Receiver() as receiver:
        hook = httpx.post(
            f"{a.url}/api/v1/webhooks",
            json={"url": receiver.url, "min_severity": "warning"},
            headers=auth["admin"],
            timeout=10,
        )
        assert hook.status_code == 201, hook.text
        for i in range(8):  # writes alternate between the replicas; each fires one alert
            replica = (a, b)[i % 2]
            assert post_exceeding(replica.url, auth, f"HOOK-{i:04d}").status_code == 201
        expected = 8
        wait_until(lambda: len(receiver.accepted) >= expected, 30, what="every delivery")
        time.sleep(1.0)  # a duplicate would arrive within the workers' next poll
        assert len(receiver.accepted) == expected
        assert receiver.duplicates == 0
        assert len(receiver.requests) == expected


def test_periodic_jobs_run_once_per_interval_and_move_when_the_leader_dies(cluster):
    (a, b), auth = cluster
    wait_until(lambda: a.leads(auth["read"]) or b.leads(auth["read"]), 10, what="a leader")
    assert a.leads(auth["read"]) != b.leads(auth["read"])
    leader, follower = (a, b) if a.leads(auth["read"]) else (b, a)
    start = (leader.refresh_runs(auth["read"]), follower.refresh_runs(auth["read"]))
    started = time.monotonic()
    time.sleep(3.0)
    end = (leader.refresh_runs(auth["read"]), follower.refresh_runs(auth["read"]))
    elapsed_s = time.monotonic() - started
    assert end[1] == start[1] == 0, "the follower ran a periodic job"
    runs = end[0] - start[0]
    assert 1 <= runs <= elapsed_s / REFRESH_S + 1, (runs, elapsed_s)

    leader.stop(signal.SIGKILL)  # no unlock: PostgreSQL frees the lock when the session ends
    killed = time.monotonic()
    wait_until(lambda: follower.leads(auth["read"]), 10, what="the follower to take over")
    wait_until(lambda: follower.refresh_runs(auth["read"]) >= 1, 10, what="a run on the follower")
    assert time.monotonic() - killed < 10
