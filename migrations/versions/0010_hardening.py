"""idempotency keys, audit log, alert note history, natural key of backlash readings

Backlash readings repeating (axis, measured_at, method) were stored twice before this revision;
the duplicates (all but the first stored row of each natural key) are deleted before the unique
constraint is added. Run ``shimcast tune`` afterwards to re-estimate every axis from what is left.

Revision ID: 0010
Revises: 0009
Create Date: 2026-12-15
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0010"
down_revision: str | None = "0009"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "idempotency_keys",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("owner", sa.String(length=40), nullable=False),
        sa.Column("key", sa.String(length=255), nullable=False),
        sa.Column("fingerprint", sa.String(length=64), nullable=False),
        sa.Column("status", sa.Integer(), nullable=True),
        sa.Column("headers", sa.JSON(), nullable=True),
        sa.Column("body", sa.LargeBinary(), nullable=True),
        sa.Column("path", sa.Text(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("completed_at", sa.DateTime(timezone=True), nullable=True),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_idempotency_keys")),
        sa.UniqueConstraint("owner", "key", name="uq_idempotency_keys_owner_key"),
    )
    with op.batch_alter_table("idempotency_keys") as batch_op:
        batch_op.create_index(
            batch_op.f("ix_idempotency_keys_created_at"), ["created_at"], unique=False
        )
    op.create_table(
        "audit_log",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("key_name", sa.String(length=200), nullable=False),
        sa.Column("key_prefix", sa.String(length=16), nullable=True),
        sa.Column("scope", sa.String(length=16), nullable=False),
        sa.Column("action", sa.String(length=200), nullable=False),
        sa.Column("target", sa.Text(), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_audit_log")),
    )
    with op.batch_alter_table("audit_log") as batch_op:
        batch_op.create_index("ix_audit_log_at", ["at"], unique=False)
    with op.batch_alter_table("alerts") as batch_op:
        batch_op.add_column(sa.Column("notes", sa.JSON(), nullable=True))

    op.execute(
        "DELETE FROM backlash_measurements WHERE id NOT IN ("
        " SELECT MIN(id) FROM backlash_measurements GROUP BY axis_id, measured_at, method)"
    )
    with op.batch_alter_table("backlash_measurements") as batch_op:
        batch_op.create_unique_constraint(
            "uq_backlash_measurements_axis_time_method", ["axis_id", "measured_at", "method"]
        )


def downgrade() -> None:
    with op.batch_alter_table("backlash_measurements") as batch_op:
        batch_op.drop_constraint("uq_backlash_measurements_axis_time_method", type_="unique")
    with op.batch_alter_table("alerts") as batch_op:
        batch_op.drop_column("notes")
    with op.batch_alter_table("audit_log") as batch_op:
        batch_op.drop_index("ix_audit_log_at")
    op.drop_table("audit_log")
    with op.batch_alter_table("idempotency_keys") as batch_op:
        batch_op.drop_index(batch_op.f("ix_idempotency_keys_created_at"))
    op.drop_table("idempotency_keys")
