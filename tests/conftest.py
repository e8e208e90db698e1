"""Shared fixtures: a migrated database on SQLite and on PostgreSQL, an app, keys per scope.

Every test that asks for ``db_url`` (or ``client``/``app`` built on it) runs twice: on a fresh
SQLite file and on PostgreSQL; ``module_db_url`` is the same for a module whose tests share one
seeded database (read only). Under pytest-xdist every worker is a session of its own: its own
SQLite template and PostgreSQL scratch databases. PostgreSQL comes from ``TEST_DATABASE_URL``
(``.ci/run`` sets it); without it the PostgreSQL half is skipped, unless
``SHIMCAST_REQUIRE_POSTGRES=1``, which turns a missing server into a failure.
"""

import contextlib
import os
import shutil
import ssl
import uuid
from collections import Counter
from collections.abc import Iterator

import factories
import httpx
import httpx._transports.default
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url
from xdist_groups import group_rank, xdist_group_of

from shimcast.auth.service import create_key
from shimcast.config import Settings
from shimcast.main import create_app
from shimcast.migrate import upgrade

POSTGRES_URL = os.environ.get("TEST_DATABASE_URL")
REQUIRE_POSTGRES = os.environ.get("SHIMCAST_REQUIRE_POSTGRES") == "1"


def pytest_collection_modifyitems(items) -> None:
    """Under pytest-xdist with ``--dist loadgroup`` (``make test``): the tests of a file run on
    one worker, so its module fixtures (a seeded fleet, a replica pair) are built once, and the
    browser tests in two groups of about equal time, so each of two workers starts one server and
    one Chromium (session fixtures) for its group and neither waits idle on the other's."""
    counts: Counter[str] = Counter()
    for item in items:
        group = xdist_group_of(item.path)
        item.add_marker(pytest.mark.xdist_group(group))
        counts[group] += 1
    # The longest groups first (tests/xdist_groups.py); a stable sort keeps a file's order.
    items.sort(
        key=lambda item: group_rank(xdist_group_of(item.path), counts[xdist_group_of(item.path)])
    )


SUITE_PASSWORD_HASH = {
    "SHIMCAST_PASSWORD_HASH_TIME_COST": "1",
    "SHIMCAST_PASSWORD_HASH_MEMORY_KIB": "8",
    "SHIMCAST_PASSWORD_HASH_PARALLELISM": "1",
}
"""argon2id at 1 pass, 8 KiB, 1 lane: microseconds a hash, where the product's defaults cost
about 0.2 s of CPU (tests/api/test_people.py checks the defaults and the dummy hash)."""


@pytest.fixture(scope="session", autouse=True)
def cheap_password_hashes() -> Iterator[None]:
    """The suite's password hashing parameters, through the product's settings: in the
    environment, so every ``Settings`` a test makes and every server it starts reads them."""
    with pytest.MonkeyPatch.context() as patch:
        for name, value in SUITE_PASSWORD_HASH.items():
            patch.setenv(name, value)
        yield


@pytest.fixture(scope="session", autouse=True)
def one_default_tls_context() -> Iterator[None]:
    """httpx's default TLS context (certifi's CA bundle, verified) made once per test process
    and shared: loading the bundle costs about 20 ms of CPU, and every app makes four at its
    start (the webhook and the source clients of ``shimcast.netguard``, each a transport's and
    its own pool's), about 0.1 s of every test that starts an app. The suite's receivers are
    plain HTTP, so no test hands the context a certificate; other arguments are passed on."""
    make = httpx.create_ssl_context
    made: dict[bool, ssl.SSLContext] = {}

    def create_ssl_context(verify=True, cert=None, trust_env=True) -> ssl.SSLContext:
        if verify is not True or cert is not None:
            return make(verify=verify, cert=cert, trust_env=trust_env)
        if trust_env not in made:
            made[trust_env] = make(verify=True, cert=None, trust_env=trust_env)
        return made[trust_env]

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(httpx, "create_ssl_context", create_ssl_context)
        patch.setattr(httpx._transports.default, "create_ssl_context", create_ssl_context)
        yield


@pytest.fixture(scope="session")
def sqlite_template(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("db") / "template.db"
    upgrade(f"sqlite:///{path}")
    return str(path)


@contextlib.contextmanager
def _scratch_postgres(prefix: str) -> Iterator[str]:
    """A new, empty PostgreSQL database on TEST_DATABASE_URL's server, dropped afterwards (the
    test is skipped without that server, or fails with SHIMCAST_REQUIRE_POSTGRES=1)."""
    if not POSTGRES_URL:
        if REQUIRE_POSTGRES:
            pytest.fail("SHIMCAST_REQUIRE_POSTGRES=1 but TEST_DATABASE_URL is not set")
        pytest.skip("TEST_DATABASE_URL not set: PostgreSQL half skipped")
    server = make_url(POSTGRES_URL)
    name = f"{prefix}_{uuid.uuid4().hex[:10]}"
    admin = create_engine(server, isolation_level="AUTOCOMMIT")
    try:
        with admin.connect() as connection:
            connection.execute(text(f'CREATE DATABASE "{name}"'))
            factories.unsynchronised(connection, name)
    except Exception as error:  # the server is down or refuses us
        if REQUIRE_POSTGRES:
            pytest.fail(f"PostgreSQL at {server.render_as_string(hide_password=True)}: {error}")
        pytest.skip(f"PostgreSQL unreachable: {error}")
    try:
        yield server.set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as connection:
            connection.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


@pytest.fixture(scope="session")
def postgres_database() -> Iterator[str]:
    """A database of its own for this test run, migrated once, dropped at the end."""
    with _scratch_postgres("shimcast_test") as url:
        upgrade(url)
        yield url


@pytest.fixture
def own_postgres_database() -> Iterator[str]:
    """An empty PostgreSQL database for one test (not migrated), e.g. one whose schema the test
    takes past the repository's migrations."""
    with _scratch_postgres("shimcast_test_own") as url:
        yield url


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request, tmp_path, sqlite_template) -> str:
    """A migrated, empty database; the test runs once per backend."""
    if request.param == "sqlite":
        path = tmp_path / "shimcast.db"
        shutil.copyfile(sqlite_template, path)
        return f"sqlite:///{path}"
    url = request.getfixturevalue("postgres_database")
    factories.empty_postgres(url)
    return url


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def module_db_url(request, tmp_path_factory, sqlite_template) -> Iterator[str]:
    """A migrated database for one module, once per backend: for a module whose tests only read
    what one module fixture wrote (a seeded fleet), so it is seeded once, not once a test. On
    SQLite a copy of the template; on PostgreSQL a scratch database of its own (the session's
    is truncated by every ``db_url`` test)."""
    if request.param == "sqlite":
        path = tmp_path_factory.mktemp("module-db") / "shimcast.db"
        shutil.copyfile(sqlite_template, path)
        yield f"sqlite:///{path}"
        return
    with _scratch_postgres("shimcast_test_module") as url:
        upgrade(url)
        yield url


@pytest.fixture
def settings(db_url) -> Settings:
    return Settings(database_url=db_url, public_read=False)


@pytest.fixture
def app(settings):
    application = create_app(settings)
    yield application
    application.state.engine.dispose()


@pytest.fixture
def client(app) -> Iterator[TestClient]:
    with TestClient(app) as test_client:
        yield test_client


@pytest.fixture
def session(app):
    with app.state.sessionmaker() as db_session:
        yield db_session


@pytest.fixture
def keys(app) -> dict[str, str]:
    """A raw key per scope."""
    with app.state.sessionmaker() as db_session:
        return {
            scope: create_key(db_session, scope, f"test-{scope}")[1]
            for scope in ("read", "ingest", "maintain", "admin")
        }


@pytest.fixture
def auth(keys) -> dict[str, dict[str, str]]:
    """Authorization headers per scope: ``client.get(url, headers=auth["read"])``."""
    return {scope: {"Authorization": f"Bearer {key}"} for scope, key in keys.items()}


@pytest.fixture
def head(client, app, auth) -> dict:
    """A head DSH-0001 with default A and C drives (written through the service: ``factories``;
    a test of ``POST /api/v1/heads`` itself posts its own)."""
    with app.state.sessionmaker() as db_session:
        return factories.create_head(db_session)
