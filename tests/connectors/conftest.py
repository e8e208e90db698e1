"""Fixtures of the connector tests: the MTConnect agent double, a head, a worker driven by hand.

The app's own connector runtime is switched off here (``sources_enabled=False``) so that each
test drives its worker step by step: every poll is then a deterministic point in the test.
"""

import asyncio
from pathlib import Path

import httpx
import pytest
from lxml import etree

from shimcast.config import Settings
from shimcast.connectors.runner import Worker
from shimcast.sim.mtconnect_agent import AgentDouble, parse_shdr

DATA = Path(__file__).parent.parent / "data" / "mtconnect"


@pytest.fixture
def settings(db_url) -> Settings:
    return Settings(
        database_url=db_url,
        public_read=False,
        sources_enabled=False,
        sources_backoff_max_s=8.0,
        sources_reversal_window_s=600.0,
    )


@pytest.fixture(scope="session")
def devices_xml() -> bytes:
    return (DATA / "Devices.xml").read_bytes()


@pytest.fixture(scope="session")
def streams_schema() -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(DATA / "MTConnectStreams_2.7_1.0.xsd")))


@pytest.fixture(scope="session")
def okuma_rows(devices_xml) -> list[tuple[str, str, str]]:
    """(timestamp, dataItemId, value) of the real Okuma capture, in file order."""
    agent = AgentDouble(devices_xml, "OKUMA")
    return parse_shdr((DATA / "okuma.txt").read_text(), list(agent.items.values()))


@pytest.fixture
def agent(devices_xml):
    double = AgentDouble(devices_xml, "OKUMA", buffer_size=4096)
    double.start()
    yield double
    double.stop()


class Driver:
    """Runs a source's worker one step at a time in a private event loop."""

    def __init__(self, app, source_id: int, loop):
        self.app = app
        self.source_id = source_id
        self.loop = loop
        self.http = httpx.AsyncClient(timeout=5.0, trust_env=False)
        self.worker = self.new_worker()

    def new_worker(self) -> Worker:
        """A fresh worker, as after a restart of the process: it knows only the stored row."""
        return Worker(
            self.app.state.sessionmaker, self.app.state.settings, self.source_id, self.http
        )

    def step(self, worker: Worker | None = None) -> float:
        return self.loop.run_until_complete((worker or self.worker).step())

    def steps_until_idle(self, limit: int = 50) -> int:
        """Step while the machine has more waiting; returns the number of steps."""
        for n in range(1, limit + 1):
            if self.step() != 0.0:
                return n
        raise AssertionError("the source never caught up")

    def close(self) -> None:
        self.loop.run_until_complete(self.worker._drop())
        self.loop.run_until_complete(self.http.aclose())


@pytest.fixture(scope="module")
def drive_loop():
    """The event loop workers (and an in-process OPC UA server) of a module's tests run in."""
    loop = asyncio.new_event_loop()
    yield loop
    loop.close()


@pytest.fixture
def drive(app, drive_loop):
    drivers = []

    def make(source_id: int) -> Driver:
        driver = Driver(app, source_id, drive_loop)
        drivers.append(driver)
        return driver

    yield make
    for driver in drivers:
        driver.close()
