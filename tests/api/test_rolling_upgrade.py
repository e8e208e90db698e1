"""A rolling upgrade on PostgreSQL: a replica of the running version keeps answering reads and
writes while ``alembic upgrade`` applies an additive migration of a newer version (a nullable
column and a new table, holding its lock a second), and serves on the upgraded schema."""

import shutil
import threading
import time
from datetime import UTC, datetime, timedelta

import httpx
from alembic import command
from alembic.script import ScriptDirectory
from sqlalchemy import inspect, text
from test_replicas import Replica

from shimcast.auth.service import create_key
from shimcast.database import make_engine, make_sessionmaker
from shimcast.migrate import REPO_ROOT, alembic_config, upgrade

PROBE = '''"""upgrade probe: an additive migration of a "newer version" (test only)

Revision ID: {revision}
Revises: {down}
"""

import sqlalchemy as sa
from alembic import op

revision = "{revision}"
down_revision = "{down}"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.add_column("heads", sa.Column("upgrade_probe_note", sa.Text(), nullable=True))
    op.create_table("upgrade_probe", sa.Column("id", sa.Integer(), primary_key=True))
    op.execute("SELECT pg_sleep(1)")  # hold the lock on heads while requests arrive


def downgrade() -> None:
    op.drop_table("upgrade_probe")
    op.drop_column("heads", "upgrade_probe_note")
'''


def test_a_replica_keeps_serving_while_an_additive_migration_runs(own_postgres_database, tmp_path):
    url = own_postgres_database
    upgrade(url)
    engine = make_engine(url)
    with make_sessionmaker(engine)() as session:
        keys = {s: create_key(session, s, f"upgrade-{s}")[1] for s in ("read", "ingest", "admin")}
    auth = {s: {"Authorization": f"Bearer {k}"} for s, k in keys.items()}
    # The newer version's migrations: today's plus the probe after the head.
    scripts = tmp_path / "migrations"
    shutil.copytree(REPO_ROOT / "migrations", scripts)
    head = ScriptDirectory.from_config(alembic_config(url)).get_current_head()
    probe = f"{head}_probe"
    (scripts / "versions" / "9999_upgrade_probe.py").write_text(
        PROBE.format(revision=probe, down=head)
    )
    newer = alembic_config(url)
    newer.set_main_option("script_location", str(scripts))

    replica = Replica("old", url, tmp_path)
    try:
        replica.wait_ready()
        http = httpx.Client(base_url=replica.url, timeout=30)
        assert http.post(
            "/api/v1/heads", json={"serial": "UPG-1"}, headers=auth["admin"]
        ).is_success
        answers: list[tuple[float, str, int]] = []
        stop = threading.Event()
        start = datetime.now(UTC) - timedelta(days=2)

        def traffic() -> None:
            i = 0
            while not stop.is_set():
                body = {
                    "measurements": [
                        {
                            "measured_at": (start + timedelta(minutes=i)).isoformat(),
                            "backlash_deg": 0.002 + 1e-6 * i,
                            "method": "ballbar",
                        }
                    ]
                }
                post = http.post(
                    "/api/v1/heads/UPG-1/axes/A/backlash", json=body, headers=auth["ingest"]
                )
                answers.append((time.monotonic(), "POST", post.status_code))
                get = http.get("/api/v1/heads?limit=10", headers=auth["read"])
                answers.append((time.monotonic(), "GET", get.status_code))
                i += 1

        worker = threading.Thread(target=traffic)
        worker.start()
        time.sleep(1.0)
        began = time.monotonic()
        command.upgrade(newer, "head")  # the newer version's `shimcast migrate`
        ended = time.monotonic()
        time.sleep(1.0)
        stop.set()
        worker.join(30)

        assert ended - began >= 1.0
        during = [a for a in answers if began <= a[0] <= ended + 0.5]
        assert any(kind == "POST" for _, kind, _ in during), "no write overlapped the migration"
        bad = [a for a in answers if not 200 <= a[2] < 300]
        assert not bad, bad[:5]
        with engine.connect() as connection:
            assert connection.scalar(text("SELECT version_num FROM alembic_version")) == probe
            assert "upgrade_probe_note" in {
                c["name"] for c in inspect(connection).get_columns("heads")
            }
        posts = sum(1 for _, kind, _ in answers if kind == "POST")
        view = http.get("/api/v1/heads/UPG-1/axes/A", headers=auth["read"]).json()
        assert view["n_readings"] == posts  # every acknowledged write stored, once
        http.close()
    finally:
        replica.stop()
        engine.dispose()
