"""Shutdown is bounded: a background task that ignores cancellation cannot hang the server."""

import asyncio
import time
from concurrent.futures import ThreadPoolExecutor

from shimcast import periodic
from shimcast.alerts.hub import AlertHub
from shimcast.config import Settings
from shimcast.database import make_engine, make_sessionmaker


async def _stubborn() -> None:
    """Swallows the first cancellation, as a task stuck in a half-closed connection would."""
    try:
        await asyncio.sleep(3600)
    except asyncio.CancelledError:
        await asyncio.sleep(3600)


def test_stop_returns_within_its_bound_and_names_the_stuck_task(tmp_path, monkeypatch, caplog):
    monkeypatch.setattr(periodic, "STOP_TIMEOUT_S", 0.3)
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'x.db'}")
    engine = make_engine(settings.database_url)
    runner = periodic.Periodic(make_sessionmaker(engine), settings, AlertHub(settings))

    async def scenario() -> float:
        runner.tasks.append(asyncio.create_task(_stubborn(), name="stubborn"))
        await asyncio.sleep(0)
        started = time.monotonic()
        await runner.stop()
        return time.monotonic() - started

    # A loop of its own in a thread: the browser tests leave Playwright's loop running here.
    with ThreadPoolExecutor(1) as pool:
        elapsed_s = pool.submit(asyncio.run, scenario()).result(timeout=30)
    engine.dispose()
    assert elapsed_s < 5.0
    assert runner.tasks == []
    assert "stubborn" in caplog.text
