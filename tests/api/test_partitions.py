"""Monthly partitions of current_samples on PostgreSQL: the migration from the plain table keeps
every row, upkeep creates months ahead and empties the default partition, retention drops whole
months (SQLite: deletes rows)."""

import os
import uuid
from datetime import UTC, datetime

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from shimcast.measurements import partitions
from shimcast.migrate import upgrade

POSTGRES_URL = os.environ.get("TEST_DATABASE_URL")
COLUMNS = "axis_id, t_s, current_a, position_deg, velocity_deg_s, load_pct"


def epoch(*args) -> float:
    return datetime(*args, tzinfo=UTC).timestamp()


@pytest.fixture
def fresh_postgres():
    """An empty PostgreSQL database of this test's own (the shared one is at the newest head)."""
    if not POSTGRES_URL:
        pytest.skip("TEST_DATABASE_URL not set")
    server = make_url(POSTGRES_URL)
    name = f"shimcast_part_{uuid.uuid4().hex[:10]}"
    admin = create_engine(server, isolation_level="AUTOCOMMIT")
    with admin.connect() as connection:
        connection.execute(text(f'CREATE DATABASE "{name}"'))
    url = server.set(database=name).render_as_string(hide_password=False)
    yield url
    with admin.connect() as connection:
        connection.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
    admin.dispose()


def sample_rows(now_s: float) -> list[dict]:
    """Samples in five different months, one long before the rest, some with NULL columns."""
    times = [epoch(2024, 2, 29, 23, 59, 59) + 0.5, epoch(2026, 1, 1), now_s - 86_400 * 40]
    times += [now_s - 3600.0 + i for i in range(50)]
    return [
        {
            "axis_id": 1 + i % 3,
            "t_s": t,
            "current_a": 0.5 + i / 7.0,
            "position_deg": None if i % 4 == 0 else i * 1.5,
            "velocity_deg_s": None if i % 5 == 0 else -i / 3.0,
            "load_pct": None if i % 2 else 10.0 + i,
        }
        for i, t in enumerate(times)
    ]


def all_rows(connection) -> list[tuple]:
    query = f"SELECT {COLUMNS} FROM current_samples ORDER BY t_s, axis_id, current_a"
    return [tuple(row) for row in connection.execute(text(query))]


def test_partition_migration_keeps_every_row(fresh_postgres):
    url = fresh_postgres
    upgrade(url, "0005")
    engine = create_engine(url)
    now_s = datetime.now(UTC).timestamp()
    rows = sample_rows(now_s)
    with engine.begin() as connection:
        connection.execute(
            text(
                f"INSERT INTO current_samples ({COLUMNS}) VALUES "
                "(:axis_id, :t_s, :current_a, :position_deg, :velocity_deg_s, :load_pct)"
            ),
            rows,
        )
        before = all_rows(connection)
    upgrade(url, "head")
    with engine.begin() as connection:
        assert all_rows(connection) == before and len(before) == len(rows)
        kind = connection.execute(
            text("SELECT relkind FROM pg_class WHERE relname = 'current_samples'")
        ).scalar()
        assert kind == "p"
        months = partitions.existing_months(connection)
        this_month = partitions.month_of(now_s)
        ahead = partitions.next_month(partitions.next_month(this_month))
        assert {(2024, 2), (2026, 1), this_month, ahead} <= months
        # Every row sits in its month's partition; the default one is empty.
        default_count = connection.execute(
            text(f"SELECT count(*) FROM {partitions.DEFAULT_PARTITION}")
        ).scalar()
        assert default_count == 0
        in_feb = connection.execute(text("SELECT count(*) FROM current_samples_y2024m02")).scalar()
        assert in_feb == 1
        # The partitioned index exists on the parent and reaches the partitions.
        plan = connection.execute(
            text(
                "EXPLAIN SELECT * FROM current_samples WHERE axis_id = 2 AND t_s BETWEEN :a AND :b"
            ),
            {"a": epoch(2026, 1, 1), "b": epoch(2026, 1, 2)},
        ).scalars()
        plan_text = "\n".join(plan)
        assert "current_samples_y2026m01" in plan_text
        assert "current_samples_y2024m02" not in plan_text  # pruned
    # Down and up again keeps the rows too.
    from alembic import command

    from shimcast.migrate import alembic_config

    command.downgrade(alembic_config(url), "0005")
    with engine.begin() as connection:
        assert all_rows(connection) == before
    upgrade(url, "head")
    with engine.begin() as connection:
        assert all_rows(connection) == before
    engine.dispose()


def test_upkeep_moves_backfill_out_of_the_default_partition(postgres_database):
    engine = create_engine(postgres_database)
    backfill_s = epoch(2019, 6, 15, 12)
    with engine.begin() as connection:
        connection.execute(text("TRUNCATE current_samples"))
        connection.execute(
            text("INSERT INTO current_samples (axis_id, t_s, current_a) VALUES (7, :t, 1.25)"),
            {"t": backfill_s},
        )
        assert (2019, 6) not in partitions.existing_months(connection)
        in_default = connection.execute(
            text(f"SELECT count(*) FROM {partitions.DEFAULT_PARTITION}")
        ).scalar()
        assert in_default == 1
    with engine.begin() as connection:
        created = partitions.upkeep(connection, ahead_months=3)
    assert (2019, 6) in created
    with engine.begin() as connection:
        assert (
            connection.execute(text("SELECT count(*) FROM current_samples_y2019m06")).scalar() == 1
        )
        assert (
            connection.execute(
                text(f"SELECT count(*) FROM {partitions.DEFAULT_PARTITION}")
            ).scalar()
            == 0
        )
        # Idempotent: nothing more to create.
        assert partitions.upkeep(connection, ahead_months=3) == []
        connection.execute(text("DROP TABLE current_samples_y2019m06"))
    engine.dispose()


def test_retention_drops_whole_months_or_deletes_rows(db_url):
    engine = create_engine(db_url)
    now_s = epoch(2026, 12, 15, 12)
    rows = [
        {"axis_id": 1, "t_s": t, "current_a": 1.0}
        for t in (epoch(2026, 9, 30, 23), epoch(2026, 10, 20), epoch(2026, 11, 20), now_s - 60)
    ]
    with engine.begin() as connection:
        if connection.dialect.name == "postgresql":
            partitions.ensure_months(
                connection, partitions.months_between((2026, 9), partitions.month_of(now_s))
            )
        connection.execute(
            text("INSERT INTO current_samples (axis_id, t_s, current_a) VALUES (1, :t_s, 1.0)"),
            rows,
        )
    # 50 days back from 2026-12-15 is 2026-10-26: September ends before it; October does not.
    with engine.begin() as connection:
        dropped, deleted = partitions.apply_retention(connection, 50.0, now_s=now_s)
        left = sorted(connection.execute(text("SELECT t_s FROM current_samples")).scalars().all())
    if engine.dialect.name == "postgresql":
        # (older months left by other tests on the shared database may go too)
        assert (2026, 9) in dropped and max(dropped) == (2026, 9) and deleted == 0
        # October is kept whole until all of it is past the cut-off.
        assert left == [epoch(2026, 10, 20), epoch(2026, 11, 20), now_s - 60]
        with engine.begin() as connection:
            assert (2026, 9) not in partitions.existing_months(connection)
    else:
        assert dropped == [] and deleted == 2
        assert left == [epoch(2026, 11, 20), now_s - 60]
    engine.dispose()


def test_partition_names_and_bounds():
    assert partitions.partition_name((2026, 3)) == "current_samples_y2026m03"
    assert partitions.is_partition("current_samples_y2026m03")
    assert partitions.is_partition("current_samples_default")
    assert not partitions.is_partition("current_samples")
    assert not partitions.is_partition("current_days")
    assert partitions.month_bounds_s((2026, 12)) == (epoch(2026, 12, 1), epoch(2027, 1, 1))
    assert partitions.month_of(epoch(2026, 12, 31, 23, 59, 59)) == (2026, 12)
    assert list(partitions.months_between((2026, 11), (2027, 2))) == [
        (2026, 11),
        (2026, 12),
        (2027, 1),
        (2027, 2),
    ]
