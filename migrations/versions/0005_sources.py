"""sources and source_gaps; connector samples may carry load in percent or only an angle

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-15
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "sources",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("kind", sa.String(length=16), nullable=False),
        sa.Column("url", sa.String(length=2000), nullable=False),
        sa.Column("head_id", sa.Integer(), nullable=False),
        sa.Column("device", sa.String(length=200), nullable=True),
        sa.Column("axes", sa.JSON(), nullable=False),
        sa.Column("interval_s", sa.Float(), nullable=False),
        sa.Column("enabled", sa.Boolean(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("state", sa.String(length=16), nullable=False),
        sa.Column("last_sequence", sa.BigInteger(), nullable=True),
        sa.Column("instance_id", sa.String(length=64), nullable=True),
        sa.Column("samples", sa.BigInteger(), nullable=False),
        sa.Column("gaps", sa.Integer(), nullable=False),
        sa.Column("restarts", sa.Integer(), nullable=False),
        sa.Column("last_error", sa.Text(), nullable=True),
        sa.Column("last_seen_at", sa.DateTime(timezone=True), nullable=True),
        sa.Column("watermarks", sa.JSON(), nullable=False),
        sa.ForeignKeyConstraint(
            ["head_id"], ["heads.id"], name=op.f("fk_sources_head_id_heads"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_sources")),
    )
    with op.batch_alter_table("sources") as batch_op:
        batch_op.create_index(batch_op.f("ix_sources_head_id"), ["head_id"], unique=False)
    op.create_table(
        "source_gaps",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("source_id", sa.Integer(), nullable=False),
        sa.Column("detected_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("kind", sa.String(length=16), nullable=False),
        sa.Column("from_sequence", sa.BigInteger(), nullable=True),
        sa.Column("to_sequence", sa.BigInteger(), nullable=True),
        sa.Column("lost", sa.BigInteger(), nullable=True),
        sa.Column("message", sa.Text(), nullable=False),
        sa.ForeignKeyConstraint(
            ["source_id"],
            ["sources.id"],
            name=op.f("fk_source_gaps_source_id_sources"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_source_gaps")),
    )
    with op.batch_alter_table("source_gaps") as batch_op:
        batch_op.create_index(
            "ix_source_gaps_source_time", ["source_id", "detected_at"], unique=False
        )
    with op.batch_alter_table("current_samples") as batch_op:
        batch_op.alter_column("current_a", existing_type=sa.Float(precision=53), nullable=True)
        batch_op.add_column(sa.Column("load_pct", sa.Float(precision=53), nullable=True))
    with op.batch_alter_table("current_days") as batch_op:
        batch_op.add_column(
            sa.Column("n_steady_load", sa.Integer(), nullable=False, server_default="0")
        )
        batch_op.add_column(sa.Column("friction_load_pct", sa.Float(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("current_days") as batch_op:
        batch_op.drop_column("friction_load_pct")
        batch_op.drop_column("n_steady_load")
    op.execute("DELETE FROM current_samples WHERE current_a IS NULL")
    with op.batch_alter_table("current_samples") as batch_op:
        batch_op.drop_column("load_pct")
        batch_op.alter_column("current_a", existing_type=sa.Float(precision=53), nullable=False)
    op.drop_table("source_gaps")
    op.drop_table("sources")
