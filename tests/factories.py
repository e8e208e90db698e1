"""Test data written through the services, as Netflix Dispatch's factories and Polar's ``create_*``
helpers do: a head with its axes, backlash readings, a shim adjustment, each as one call that
goes the way a request's write goes (``shimcast.pipeline``), without an HTTP round trip.

HTTP stays for the contract tests, which test the answer of the route itself (a 201, a 422, an
audit entry of the request); everything a test only needs to exist comes from here.
"""

import contextlib
import json
import os
import sqlite3
import uuid
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta

from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session
from sqlalchemy.pool import NullPool

from shimcast import pipeline
from shimcast.auth import users
from shimcast.config import settings_of
from shimcast.fleet.models import Axis
from shimcast.fleet.schemas import DriveIn, HeadCreate
from shimcast.fleet.service import get_axis
from shimcast.fleet.views import head_view
from shimcast.measurements.schemas import AdjustmentIn, BacklashIn
from shimcast.models import metadata

LASER = "laser_interferometer"


def iso(moment: datetime) -> str:
    """An aware datetime as the API's examples write it: ISO 8601 with ``Z``."""
    return moment.astimezone(UTC).isoformat().replace("+00:00", "Z")


def create_head(
    session: Session,
    serial: str = "DSH-0001",
    *,
    name: str = "Fork head 1",
    machine: str = "MC-7",
    site: str = "Augsburg",
    axes: dict[str, dict] | None = None,
) -> dict:
    """A head (default A and C drives, or ``axes``: name → drive fields), committed as
    ``POST /api/v1/heads`` commits it; returns what that route answers (``HeadOut``'s fields)."""
    body = HeadCreate(
        serial=serial,
        name=name,
        machine=machine,
        site=site,
        axes=None if axes is None else {n: DriveIn(**d) for n, d in axes.items()},
    )
    head = pipeline.create_head(session, body)
    return head_view(session, head, settings_of(session))


def reading(
    measured_at: datetime, backlash_deg: float = 0.002, method: str = LASER, **extra
) -> dict:
    """One backlash reading as a request body's row."""
    return {
        "measured_at": iso(measured_at),
        "backlash_deg": backlash_deg,
        "method": method,
        **extra,
    }


def readings(
    values_deg, *, end: datetime | None = None, every_days: float = 2.0, method: str = LASER
) -> list[dict]:
    """Rows of ``values_deg``, one every ``every_days``, the last at ``end`` (default: now)."""
    end = end or datetime.now(UTC)
    n = len(values_deg)
    return [
        reading(end - timedelta(days=every_days * (n - 1 - i)), value, method)
        for i, value in enumerate(values_deg)
    ]


def axis_of(session: Session, serial: str = "DSH-0001", axis: str = "A") -> Axis:
    return get_axis(session, serial, axis)


def add_readings(
    session: Session, rows: list[dict], serial: str = "DSH-0001", axis: str = "A"
) -> pipeline.BacklashIngested:
    """Store, estimate and judge ``rows`` (request-body rows) in one transaction, as
    ``POST …/backlash`` does."""
    body = [BacklashIn.model_validate_json(json.dumps(row)) for row in rows]  # as a body is read
    return pipeline.add_backlash(session, axis_of(session, serial, axis), body)


def add_adjustment(session: Session, serial: str = "DSH-0001", axis: str = "A", **fields) -> None:
    """Store an adjustment (``AdjustmentIn``'s fields; ``performed_at`` an aware datetime or
    ISO text), as ``POST …/adjustments`` does."""
    body = AdjustmentIn.model_validate_json(json.dumps(fields, default=iso))
    pipeline.add_adjustment(session, axis_of(session, serial, axis), body)


PASSWORD = "correct horse battery"
"""The password of :func:`create_user`'s people."""


def create_user(
    session: Session, login: str, role: str, sites: tuple[str, ...] = (), password=PASSWORD
) -> None:
    """A local account, committed as ``shimcast users create`` commits it."""
    users.create_user(session, login, role, sites=sites, password=password)
    session.commit()


def sign_in(client, login: str, password: str = PASSWORD) -> str:
    """Sign ``client`` in (its cookie jar keeps the session); returns the CSRF token."""
    response = client.post("/auth/login", json={"login": login, "password": password})
    assert response.status_code == 200, response.text
    return response.json()["csrf_token"]


@contextlib.contextmanager
def copy_of(template_url: str, directory) -> Iterator[str]:
    """A database of its own with ``template_url``'s schema and rows, for one test that writes
    on a fleet seeded once per module (``module_db_url``): on SQLite a backup into
    ``directory`` (SQLite's online backup, so rows still in the write-ahead log come along), on
    PostgreSQL ``CREATE DATABASE … TEMPLATE``, dropped afterwards. The template must have no
    open connections of its own (dispose its engine first)."""
    url = make_url(template_url)
    if url.get_backend_name() == "sqlite":
        path = directory / f"copy_{uuid.uuid4().hex[:10]}.db"
        with (
            contextlib.closing(sqlite3.connect(url.database)) as source,
            contextlib.closing(sqlite3.connect(path)) as target,
        ):
            source.backup(target)
        yield f"sqlite:///{path}"
        return
    name = f"shimcast_test_copy_{uuid.uuid4().hex[:10]}"
    server = os.environ.get("TEST_DATABASE_URL") or url.set(database="postgres")
    admin = create_engine(make_url(server), isolation_level="AUTOCOMMIT")
    try:
        with admin.connect() as connection:
            connection.execute(text(f'CREATE DATABASE "{name}" TEMPLATE "{url.database}"'))
            unsynchronised(connection, name)
        yield url.set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as connection:
            connection.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


def unsynchronised(admin, name: str) -> None:
    """Commits on the scratch database ``name`` answer before their WAL reaches the disk
    (``synchronous_commit = off`` for every later connection to it): a test database need not
    outlive a crash of the server, and a commit then costs about 1 ms instead of one fsync
    (3–8 ms here, more on a loaded machine). What a commit makes visible, and when, is the same;
    only durability is given up."""
    admin.execute(text(f'ALTER DATABASE "{name}" SET synchronous_commit = off'))


def empty_postgres(url: str) -> None:
    """Every table of the PostgreSQL database ``url`` emptied and its id sequences restarted at
    1, as ``TRUNCATE … RESTART IDENTITY CASCADE`` does, but with ``DELETE``: a truncate gives
    every table a new file (about 0.2–0.7 s for the 27 tables, whatever they hold), deleting
    the few rows a test wrote takes milliseconds. Children first, so no foreign key objects;
    ``current_samples``' partitions are emptied through it."""
    engine = create_engine(url, poolclass=NullPool)
    with engine.begin() as connection:
        for table in reversed(metadata.sorted_tables):
            connection.execute(table.delete())
        connection.execute(
            text(
                "SELECT setval(c.oid, 1, false) FROM pg_class c"
                " JOIN pg_namespace n ON n.oid = c.relnamespace"
                " WHERE c.relkind = 'S' AND n.nspname = current_schema()"
            )
        )
    engine.dispose()
