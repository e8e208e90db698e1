"""A real uvicorn server: hostile 100 MB bodies are refused from the headers, and the server's
resident memory (VmHWM, the peak RSS, from /proc/<pid>/status) barely moves.

Issue 10 measured 203 → 817 MB RSS for one 100 MB body without a key before the guard existed.
"""

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from shimcast.auth.service import create_key
from shimcast.database import make_engine, make_sessionmaker
from shimcast.migrate import upgrade

CHUNK = b" " * (1024 * 1024)
CURRENT = "/api/v1/heads/DSH-0001/axes/A/current"
# Growth allowed in peak RSS: well below the 100 MB sent, above allocator noise. A streamed body
# that is accepted up to its route's cap (20 MB for …/current) may add that cap.
NOISE_MB = 25


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def memory_mb(pid: int) -> dict[str, float]:
    values = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        name, _, rest = line.partition(":")
        if name in ("VmRSS", "VmHWM"):
            values[name] = int(rest.split()[0]) / 1024
    return values


def send_hostile(
    port: int, path: str, headers: dict[str, str], chunked: bool, body_mb: int
) -> tuple[int, float]:
    """Send ``body_mb`` MB (or until the server hangs up); return the status and seconds taken."""
    body_bytes = body_mb * len(CHUNK)
    started = time.monotonic()
    head = [f"POST {path} HTTP/1.1", "Host: 127.0.0.1", "Content-Type: application/json"]
    head += [f"{k}: {v}" for k, v in headers.items()]
    head.append("Transfer-Encoding: chunked" if chunked else f"Content-Length: {body_bytes}")
    with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
        sock.sendall(("\r\n".join(head) + "\r\n\r\n").encode())
        try:
            for _ in range(body_mb):
                if chunked:
                    sock.sendall(b"%x\r\n" % len(CHUNK) + CHUNK + b"\r\n")
                else:
                    sock.sendall(CHUNK)
            if chunked:
                sock.sendall(b"0\r\n\r\n")
        except (BrokenPipeError, ConnectionResetError):
            pass  # the server answered and closed without reading the rest: what we want
        reply = b""
        try:
            while b"\r\n" not in reply:
                data = sock.recv(65536)
                if not data:
                    break
                reply += data
        except ConnectionResetError:
            pass
    status = int(reply.split(b" ", 2)[1]) if reply.startswith(b"HTTP/") else 0
    return status, time.monotonic() - started


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    path = tmp_path_factory.mktemp("rss") / "rss.db"
    url = f"sqlite:///{path}"
    upgrade(url)
    engine = make_engine(url)
    with make_sessionmaker(engine)() as session:
        key = create_key(session, "ingest", "rss")[1]
    engine.dispose()
    port = free_port()
    env = {
        **os.environ,
        "SHIMCAST_DATABASE_URL": url,
        "SHIMCAST_ALERTS_REFRESH_ENABLED": "false",
        "SHIMCAST_TUNE_INTERVAL_S": "0",
    }
    process = subprocess.Popen(
        [sys.executable, "-m", "uvicorn", "--factory", "shimcast.main:create_app"]
        + ["--host", "127.0.0.1", "--port", str(port), "--log-level", "warning"],
        env=env,
    )
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"http://127.0.0.1:{port}/api/v1/health").status_code == 200:
                    break
            except httpx.TransportError:
                time.sleep(0.2)
        else:
            pytest.fail("uvicorn did not start")
        # Warm up the routes once so that lazy imports do not count as growth.
        httpx.post(f"http://127.0.0.1:{port}{CURRENT}", json={})
        httpx.post(f"http://127.0.0.1:{port}/api/v1/calc/worm", json={"backlash_deg": 0.001})
        yield process.pid, port, key
    finally:
        process.terminate()
        process.wait(timeout=10)


@pytest.mark.parametrize(
    ("path", "with_key", "chunked", "body_mb", "expected", "allowed_mb"),
    [
        # Without a key: 401 from the headers, whether the length is declared or streamed…
        (CURRENT, False, True, 100, 401, NOISE_MB),
        (CURRENT, False, False, 15, 401, NOISE_MB),  # under the route's 20 MB cap
        # …and a declared length over the cap is a 413 before the key is even looked up.
        (CURRENT, False, False, 100, 413, NOISE_MB),
        (CURRENT, True, False, 100, 413, NOISE_MB),
        # With a key, a streamed body is read up to the cap (20 MB), then cut off.
        (CURRENT, True, True, 100, 413, NOISE_MB + 20),
        ("/api/v1/calc/worm", False, False, 100, 413, NOISE_MB),
        ("/api/v1/calc/worm", False, True, 100, 413, NOISE_MB),
    ],
)
def test_hostile_body_leaves_memory_alone(
    server, path, with_key, chunked, body_mb, expected, allowed_mb
):
    pid, port, key = server
    before = memory_mb(pid)
    headers = {"Authorization": f"Bearer {key}"} if with_key else {}
    status, seconds = send_hostile(port, path, headers, chunked, body_mb)
    after = memory_mb(pid)
    growth = after["VmHWM"] - before["VmHWM"]
    print(
        f"{path} {body_mb} MB key={with_key} chunked={chunked}: {status} in {seconds:.2f} s, "
        f"RSS {before['VmRSS']:.0f} -> {after['VmRSS']:.0f} MB, peak +{growth:.1f} MB"
    )
    assert status == expected
    assert growth < allowed_mb
    health = httpx.get(f"http://127.0.0.1:{port}/api/v1/health", timeout=5)
    assert health.status_code == 200
