"""notification channels (Slack, Teams, e-mail) and silenced deliveries

Revision ID: 0011
Revises: 0010
Create Date: 2026-12-15
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0011"
down_revision: str | None = "0010"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("webhook_subscriptions") as batch_op:
        batch_op.add_column(
            sa.Column("kind", sa.String(length=16), server_default="standard", nullable=False)
        )
        batch_op.add_column(sa.Column("recipients", sa.JSON(), nullable=True))
    with op.batch_alter_table("webhook_deliveries") as batch_op:
        batch_op.add_column(sa.Column("silence_id", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("silenced_at", sa.DateTime(timezone=True), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("webhook_deliveries") as batch_op:
        batch_op.drop_column("silenced_at")
        batch_op.drop_column("silence_id")
    with op.batch_alter_table("webhook_subscriptions") as batch_op:
        batch_op.drop_column("recipients")
        batch_op.drop_column("kind")
