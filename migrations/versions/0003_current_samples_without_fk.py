"""current_samples without the foreign key to axes

PostgreSQL checks a foreign key row by row during COPY, which made the bulk ingest of motor
current 2.5–3× slower than COPY into the same table without it (docs/benchmarks.md). The ingest
route resolves the axis before it writes, so the key guarded nothing on that path.

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-13
"""

from collections.abc import Sequence

from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("current_samples") as batch_op:
        batch_op.drop_constraint("fk_current_samples_axis_id_axes", type_="foreignkey")


def downgrade() -> None:
    with op.batch_alter_table("current_samples") as batch_op:
        batch_op.create_foreign_key(
            "fk_current_samples_axis_id_axes", "axes", ["axis_id"], ["id"], ondelete="CASCADE"
        )
