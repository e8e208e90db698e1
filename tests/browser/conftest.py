"""A real Shimcast server on a seeded SQLite database, and Chromium driven by Playwright."""

import os
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path

import httpx
import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
REPO = Path(__file__).resolve().parents[2]
SERVE = (
    "import sys, uvicorn\n"
    "from shimcast.config import Settings\n"
    "from shimcast.main import create_app\n"
    "app = create_app(Settings(database_url=sys.argv[1], public_read=True, events_ping_s=5))\n"
    "uvicorn.run(app, host='127.0.0.1', port=int(sys.argv[2]), log_level='warning')\n"
)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def positioning_run(measured_at: datetime, reversal_deg: float) -> dict:
    """Five bidirectional runs over five targets with a known reversal and a small slope."""
    targets = [-90.0, -45.0, 0.0, 45.0, 90.0]
    forward = [
        [0.0004 + 0.00001 * t / 90 + 0.00002 * ((i + j) % 3 - 1) for j, t in enumerate(targets)]
        for i in range(5)
    ]
    backward = [[x - reversal_deg for x in run] for run in forward]
    return {
        "measured_at": measured_at.isoformat(),
        "temperature_c": 21.5,
        "targets_deg": targets,
        "forward": forward,
        "backward": backward,
    }


@dataclass
class Server:
    base_url: str
    keys: dict[str, str]
    process: subprocess.Popen = field(repr=False)

    def api(self, method: str, path: str, scope: str | None = None, **kwargs) -> httpx.Response:
        headers = {"Authorization": f"Bearer {self.keys[scope]}"} if scope else {}
        return httpx.request(method, self.base_url + path, headers=headers, timeout=30, **kwargs)

    def get(self, path: str) -> dict:
        response = self.api("GET", path)
        response.raise_for_status()
        return response.json()


def launch_server(
    url: str, keys: dict[str, str], env: dict[str, str] | None = None, port: int | None = None
) -> Server:
    """``shimcast`` on ``url`` in a process of its own (settings beyond the SERVE line from
    ``env``, as SHIMCAST_… variables), up and answering its health check."""
    port = port or free_port()
    process = subprocess.Popen(
        [sys.executable, "-c", SERVE, url, str(port)],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        env={**os.environ, **(env or {})},
    )
    srv = Server(f"http://127.0.0.1:{port}", keys, process)
    deadline = time.monotonic() + 60
    while True:
        if process.poll() is not None:
            raise RuntimeError(f"server exited with {process.returncode}")
        try:
            if httpx.get(f"{srv.base_url}/api/v1/health", timeout=1).status_code == 200:
                return srv
        except httpx.TransportError:
            pass
        if time.monotonic() > deadline:
            process.kill()
            raise RuntimeError("server did not come up")
        time.sleep(0.1)


def stop_server(srv: Server) -> None:
    srv.process.terminate()
    try:
        srv.process.wait(timeout=5)
    except subprocess.TimeoutExpired:
        srv.process.kill()
        srv.process.wait()


@pytest.fixture(scope="session")
def chromium_path() -> str:
    if not os.path.exists(CHROMIUM):
        if os.environ.get("SHIMCAST_REQUIRE_BROWSER") == "1":
            pytest.fail(f"{CHROMIUM} is missing and SHIMCAST_REQUIRE_BROWSER=1")
        pytest.skip(f"{CHROMIUM} is not installed")
    return CHROMIUM


@pytest.fixture(scope="session")
def server(tmp_path_factory, chromium_path) -> Server:
    from shimcast.auth.service import create_key
    from shimcast.database import make_engine, make_sessionmaker
    from shimcast.demo import load_demo
    from shimcast.migrate import upgrade

    url = f"sqlite:///{tmp_path_factory.mktemp('dash') / 'shimcast.db'}"
    upgrade(url)
    engine = make_engine(url)
    with make_sessionmaker(engine)() as session:
        load_demo(session, n_heads=4)
        keys = {
            scope: create_key(session, scope, f"browser-{scope}")[1]
            for scope in ("ingest", "maintain", "admin")
        }
    engine.dispose()
    # The sources panel's agent double listens on 127.0.0.1.
    srv = launch_server(url, keys, env={"SHIMCAST_SOURCE_ALLOWED_NETWORKS": "127.0.0.0/8"})
    now = datetime.now(UTC)
    for days_ago, reversal in ((200, 0.0021), (100, 0.0027), (3, 0.0034)):
        response = srv.api(
            "POST",
            "/api/v1/heads/DSH-0001/axes/A/positioning",
            "ingest",
            json=positioning_run(now - timedelta(days=days_ago), reversal),
        )
        assert response.status_code == 201, response.text
    yield srv
    stop_server(srv)


@pytest.fixture(scope="session")
def chromium(chromium_path):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium_path, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


class Tab:
    """A page with its console errors collected; ``open`` waits for the page's ready flag."""

    def __init__(self, page, base_url: str):
        self.page = page
        self.base_url = base_url
        self.errors: list[str] = []
        page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))

    def open(self, path: str) -> None:
        self.page.goto(self.base_url + path)
        self.page.wait_for_function("document.body.dataset.ready === '1'", timeout=20_000)

    def settle(self) -> None:
        """Wait until the fleet table shows the answer to the last filter or sort change (the
        server filters and sorts; ``#fleet-body`` is ``data-loading`` while a page is asked)."""
        self.page.wait_for_function("!document.getElementById('fleet-body').dataset.loading")

    def sign_in(self, key: str) -> None:
        self.page.click("#signin-button")
        self.page.fill("#signin-key", key)
        self.page.click("#signin-form button[type=submit]")
        self.page.wait_for_function(
            "document.getElementById('signin-button').dataset.signedIn === '1'"
        )


@pytest.fixture
def tab(chromium, server):
    context = chromium.new_context(viewport={"width": 1366, "height": 900})
    t = Tab(context.new_page(), server.base_url)
    yield t
    context.close()
