"""Shared bench plumbing: a fresh database per bench and the real server in a subprocess.

    with fresh_database("ingest") as url:          # PostgreSQL shimcast_bench_ingest, migrated
        key = create_key(url, "admin")
        with running_server(url) as base_url:      # uvicorn on a free 127.0.0.1 port
            ...

``fresh_database(name, "sqlite")`` gives a migrated SQLite file in a temporary directory instead.
Run as a script (``python bench/_server.py URL PORT``) it serves ``create_app`` on that port.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import psycopg

PG_HOST = os.environ.get("BENCH_PG_HOST", "127.0.0.1")
PG_PORT = int(os.environ.get("BENCH_PG_PORT", "5432"))
PG_USER = os.environ.get("BENCH_PG_USER", "postgres")
PG_ADMIN_DSN = f"host={PG_HOST} port={PG_PORT} user={PG_USER} dbname=postgres"


def pg_url(dbname: str) -> str:
    return f"postgresql+psycopg://{PG_USER}@{PG_HOST}:{PG_PORT}/{dbname}"


def _pg_admin(sql: str) -> None:
    with psycopg.connect(PG_ADMIN_DSN, autocommit=True) as connection:
        connection.execute(sql)


@contextlib.contextmanager
def fresh_database(
    name: str, dialect: str = "postgresql", migrate: bool = True, keep: bool = False
) -> Iterator[str]:
    """A new, migrated database ``shimcast_bench_<name>`` (or SQLite file); dropped afterwards."""
    from shimcast.migrate import upgrade

    if dialect == "sqlite":
        with tempfile.TemporaryDirectory(prefix=f"shimcast_bench_{name}_") as directory:
            url = f"sqlite:///{Path(directory) / 'bench.db'}"
            if migrate:
                upgrade(url)
            yield url
        return
    dbname = f"shimcast_bench_{name}"
    _pg_admin(f'DROP DATABASE IF EXISTS "{dbname}" WITH (FORCE)')
    _pg_admin(f'CREATE DATABASE "{dbname}"')
    try:
        url = pg_url(dbname)
        if migrate:
            upgrade(url)
        yield url
    finally:
        if not keep:
            _pg_admin(f'DROP DATABASE IF EXISTS "{dbname}" WITH (FORCE)')


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def create_key(database_url: str, scope: str) -> str:
    """A raw API key of ``scope`` stored in the database (as the CLI's ``keys create`` does)."""
    from shimcast.auth.service import create_key as store_key
    from shimcast.database import make_engine, make_sessionmaker

    engine = make_engine(database_url)
    with make_sessionmaker(engine)() as session:
        _row, raw_key = store_key(session, scope, f"bench-{scope}")
    engine.dispose()
    return raw_key


@contextlib.contextmanager
def running_server(
    database_url: str, timeout_s: float = 60.0, info: dict | None = None
) -> Iterator[str]:
    """The real app (``create_app(Settings(database_url, public_read=True))``) under uvicorn.
    ``info``, if given, receives the server's ``pid``."""
    port = free_port()
    process = subprocess.Popen(
        [sys.executable, str(Path(__file__).resolve()), database_url, str(port)],
        stdout=subprocess.DEVNULL,
    )
    base_url = f"http://127.0.0.1:{port}"
    if info is not None:
        info["pid"] = process.pid
    with serving(process, base_url, timeout_s):
        yield base_url


@contextlib.contextmanager
def serving(
    process: subprocess.Popen, base_url: str, timeout_s: float, path: str = "/api/v1/health"
):
    """Wait until the server ``process`` answers 200 at ``path``; stop it on leaving."""
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            if process.poll() is not None:
                raise RuntimeError(f"server exited with {process.returncode}")
            try:
                if httpx.get(f"{base_url}{path}", timeout=1.0).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError("server did not come up")
            time.sleep(0.1)
        yield
    finally:
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def _serve(database_url: str, port: int) -> None:
    import uvicorn

    from shimcast.config import Settings
    from shimcast.main import create_app

    app = create_app(Settings(database_url=database_url, public_read=True))
    uvicorn.run(app, host="127.0.0.1", port=port, log_level="warning", access_log=False)


if __name__ == "__main__":
    _serve(sys.argv[1], int(sys.argv[2]))
