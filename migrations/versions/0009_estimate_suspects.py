"""axis_estimates: suspect readings and the accelerating-wear model probability

n_suspects: gated readings a pending step/growth-change hypothesis may still confirm (status
"review" while > 0); accel_probability: the accelerating-wear model's probability.

Revision ID: 0009
Revises: 0008
Create Date: 2026-12-15
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0009"
down_revision: str | None = "0008"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("axis_estimates") as batch_op:
        batch_op.add_column(
            sa.Column("n_suspects", sa.Integer(), nullable=False, server_default="0")
        )
        batch_op.add_column(sa.Column("accel_probability", sa.Float(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("axis_estimates") as batch_op:
        batch_op.drop_column("accel_probability")
        batch_op.drop_column("n_suspects")
