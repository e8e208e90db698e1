"""Motor-current samples by month: PostgreSQL range partitions, their upkeep and retention.

On PostgreSQL ``current_samples`` is partitioned by ``RANGE (t_s)`` (epoch seconds), one
partition a calendar month (UTC) named ``current_samples_yYYYYmMM``, plus
``current_samples_default`` for any time no monthly partition covers (backfill older than the
partitions made so far). The leader's upkeep job creates the months ahead before they start and
moves whatever landed in the default partition into a monthly one, so the default stays empty in
steady state. Retention drops a whole month once it lies entirely before the cut-off; SQLite keeps
one plain table and deletes rows instead.

Retention loses nothing the estimates need: a batch's samples are folded into ``current_days``
(daily friction and duty) in the same transaction that stores them, so by the time a sample is
old enough to drop its day has long been folded.
"""

import re
import time
from collections.abc import Iterable, Iterator
from datetime import UTC, datetime

from sqlalchemy import Connection, text

from shimcast.core.units import SECONDS_PER_DAY

TABLE = "current_samples"
DEFAULT_PARTITION = "current_samples_default"
_MONTHLY = re.compile(r"^current_samples_y(\d{4})m(\d{2})$")

Month = tuple[int, int]  # (year, month 1–12)


def is_partition(name: str) -> bool:
    """A partition of ``current_samples`` (Alembic compares the parent only)."""
    return name == DEFAULT_PARTITION or _MONTHLY.match(name) is not None


def partition_name(month: Month) -> str:
    return f"current_samples_y{month[0]:04d}m{month[1]:02d}"


def month_of(t_s: float) -> Month:
    moment = datetime.fromtimestamp(t_s, UTC)
    return moment.year, moment.month


def next_month(month: Month) -> Month:
    year, number = month
    return (year + 1, 1) if number == 12 else (year, number + 1)


def month_bounds_s(month: Month) -> tuple[float, float]:
    """[start, end) of the month in epoch seconds, UTC."""
    start = datetime(month[0], month[1], 1, tzinfo=UTC)
    following = next_month(month)
    end = datetime(following[0], following[1], 1, tzinfo=UTC)
    return start.timestamp(), end.timestamp()


def months_between(first: Month, last: Month) -> Iterator[Month]:
    month = first
    while month <= last:
        yield month
        month = next_month(month)


def existing_months(connection: Connection) -> set[Month]:
    names = connection.execute(
        text(
            "SELECT c.relname FROM pg_inherits i JOIN pg_class c ON c.oid = i.inhrelid "
            "WHERE i.inhparent = CAST(:parent AS regclass)"
        ),
        {"parent": TABLE},
    ).scalars()
    months = set()
    for name in names:
        match = _MONTHLY.match(name)
        if match:
            months.add((int(match[1]), int(match[2])))
    return months


def create_month(connection: Connection, month: Month) -> None:
    """Create the month's partition, moving its rows out of the default partition first.

    The default partition is locked for the few statements this takes, so no sample of the month
    can land there between the move and the attach (which would make the attach fail).
    """
    name = partition_name(month)
    start_s, end_s = month_bounds_s(month)
    bounds = {"start": start_s, "end": end_s}
    connection.execute(text(f"LOCK TABLE {DEFAULT_PARTITION} IN ACCESS EXCLUSIVE MODE"))
    connection.execute(text(f"CREATE TABLE {name} (LIKE {TABLE} INCLUDING DEFAULTS)"))
    connection.execute(
        text(
            f"WITH moved AS (DELETE FROM {DEFAULT_PARTITION} "
            "WHERE t_s >= :start AND t_s < :end RETURNING *) "
            f"INSERT INTO {name} SELECT * FROM moved"
        ),
        bounds,
    )
    # Literal bounds: partition bounds cannot be bind parameters. repr() of a float is exact.
    connection.execute(
        text(
            f"ALTER TABLE {TABLE} ATTACH PARTITION {name} "
            f"FOR VALUES FROM ({start_s!r}) TO ({end_s!r})"
        )
    )


def default_partition_months(connection: Connection) -> list[Month]:
    first, last = connection.execute(
        text(f"SELECT min(t_s), max(t_s) FROM {DEFAULT_PARTITION}")
    ).one()
    if first is None:
        return []
    return list(months_between(month_of(first), month_of(last)))


def ensure_months(connection: Connection, months: Iterable[Month]) -> list[Month]:
    """Create every given month that has no partition yet; returns those created."""
    have = existing_months(connection)
    created = []
    for month in sorted(set(months) - have):
        create_month(connection, month)
        created.append(month)
    return created


def upkeep(connection: Connection, ahead_months: int, now_s: float | None = None) -> list[Month]:
    """PostgreSQL: partitions from this month to ``ahead_months`` ahead, and one for every month
    found in the default partition. Run in a transaction of its own."""
    now_s = time.time() if now_s is None else now_s
    month = month_of(now_s)
    wanted = [month]
    for _ in range(ahead_months):
        month = next_month(month)
        wanted.append(month)
    wanted += default_partition_months(connection)
    return ensure_months(connection, wanted)


def apply_retention(connection: Connection, retention_days: float, now_s: float | None = None):
    """Forget samples older than ``retention_days``: on PostgreSQL whole months that end before
    the cut-off are dropped (a month is kept until all of it is past), older rows of the default
    partition deleted; on SQLite the rows are deleted. Returns ``(dropped partitions, deleted
    rows)``."""
    now_s = time.time() if now_s is None else now_s
    cutoff_s = now_s - retention_days * SECONDS_PER_DAY
    if connection.dialect.name != "postgresql":
        deleted = connection.execute(
            text(f"DELETE FROM {TABLE} WHERE t_s < :cutoff"), {"cutoff": cutoff_s}
        ).rowcount
        return [], deleted
    dropped = []
    for month in sorted(existing_months(connection)):
        if month_bounds_s(month)[1] <= cutoff_s:
            connection.execute(text(f"DROP TABLE {partition_name(month)}"))
            dropped.append(month)
    deleted = connection.execute(
        text(f"DELETE FROM {DEFAULT_PARTITION} WHERE t_s < :cutoff"), {"cutoff": cutoff_s}
    ).rowcount
    return dropped, deleted
