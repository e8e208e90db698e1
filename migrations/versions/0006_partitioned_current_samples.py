"""current_samples range-partitioned by month on PostgreSQL

The table is renamed aside, a partitioned table of the same columns and index takes its name
with a default partition and one partition per month from the oldest stored sample to two months
ahead, and every row is copied across (the counts are compared before the old table is dropped).
SQLite keeps its plain table.

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-15
"""

import time
from collections.abc import Sequence

from alembic import op
from sqlalchemy import text

from shimcast.measurements import partitions

revision: str = "0006"
down_revision: str | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

AHEAD_MONTHS = 2


def upgrade() -> None:
    connection = op.get_bind()
    if connection.dialect.name != "postgresql":
        return
    op.execute("ALTER TABLE current_samples RENAME TO current_samples_unpartitioned")
    op.execute("ALTER INDEX ix_current_samples_axis_t RENAME TO ix_current_samples_unpartitioned")
    # LIKE: the same columns, types and NOT NULLs, whatever earlier revisions made them.
    op.execute(
        "CREATE TABLE current_samples (LIKE current_samples_unpartitioned INCLUDING DEFAULTS) "
        "PARTITION BY RANGE (t_s)"
    )
    op.execute("CREATE INDEX ix_current_samples_axis_t ON current_samples (axis_id, t_s)")
    op.execute(f"CREATE TABLE {partitions.DEFAULT_PARTITION} PARTITION OF current_samples DEFAULT")
    first = connection.execute(text("SELECT min(t_s) FROM current_samples_unpartitioned")).scalar()
    partitions.upkeep(connection, AHEAD_MONTHS)
    if first is not None:
        months = partitions.months_between(
            partitions.month_of(first), partitions.month_of(time.time())
        )
        partitions.ensure_months(connection, months)
    op.execute("INSERT INTO current_samples SELECT * FROM current_samples_unpartitioned")
    copied, stored = connection.execute(
        text(
            "SELECT (SELECT count(*) FROM current_samples), "
            "(SELECT count(*) FROM current_samples_unpartitioned)"
        )
    ).one()
    if copied != stored:
        raise RuntimeError(f"copied {copied} of {stored} current samples; nothing changed")
    op.execute("DROP TABLE current_samples_unpartitioned")


def downgrade() -> None:
    connection = op.get_bind()
    if connection.dialect.name != "postgresql":
        return
    op.execute("ALTER TABLE current_samples RENAME TO current_samples_partitioned")
    op.execute("ALTER INDEX ix_current_samples_axis_t RENAME TO ix_current_samples_partitioned")
    op.execute("CREATE TABLE current_samples (LIKE current_samples_partitioned INCLUDING DEFAULTS)")
    op.execute("INSERT INTO current_samples SELECT * FROM current_samples_partitioned")
    op.execute("DROP TABLE current_samples_partitioned")
    op.execute("CREATE INDEX ix_current_samples_axis_t ON current_samples (axis_id, t_s)")
